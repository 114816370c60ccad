"""The scene graph: typed nodes and relations on networkx, persistence, and building it from a scan.

``G = (V, E)`` with ``v_i = (ξ_i, c_i, Φ_i, s_i)`` (pose, class, motion primitives, state) as in
the SpotLight paper. Build it from an instance-segmented point cloud
(:meth:`SceneGraph.from_instances`, :func:`read_instance_predictions`), add the light switches the
3D segmentation misses (:func:`register_switches`), learn ``controls`` edges by interaction
(:func:`spotlight.explore.discover_wiring`), and save it (:meth:`SceneGraph.to_json`).
"""

from __future__ import annotations

from spotlight.scene_graph._records import (
    ControlEvidence,
    NodeKind,
    OrientedBox,
    Relation,
    RelationKind,
    SceneNode,
)
from spotlight.scene_graph._register import RegisterConfig, register_switches
from spotlight.scene_graph._scene import SceneGraph

__all__ = [
    "ControlEvidence",
    "NodeKind",
    "OrientedBox",
    "RegisterConfig",
    "Relation",
    "RelationKind",
    "SceneGraph",
    "SceneNode",
    "register_switches",
]
