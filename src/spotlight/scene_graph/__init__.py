"""The scene graph: typed nodes and relations on networkx, persistence, and building it from a scan.

``G = (V, E)`` with ``v_i = (ξ_i, c_i, Φ_i, s_i)`` (pose, class, motion primitives, state) as in
the SpotLight paper. Build it from an instance-segmented point cloud
(:meth:`SceneGraph.from_instances`, :func:`read_instance_predictions`), add the light switches the
3D segmentation misses (:func:`register_switches`), learn ``controls`` edges by interaction
(:func:`spotlight.explore.discover_wiring`), and save it (:meth:`SceneGraph.to_json`).
"""

from __future__ import annotations

from spotlight.scene_graph._build import (
    SCANNET200_SUBSET,
    InstancePredictions,
    add_spatial_relations,
    read_instance_predictions,
    read_label_mapping,
)
from spotlight.scene_graph._io import FORMAT, SCHEMA_VERSION, atomic_write_text
from spotlight.scene_graph._records import (
    LAMP_LABELS,
    SWITCH_LABELS,
    AttributeValue,
    ControlEvidence,
    NodeKind,
    NodeState,
    OrientedBox,
    Relation,
    RelationKind,
    SceneNode,
    kind_from_label,
)
from spotlight.scene_graph._register import RegisterConfig, SupportsDetect, register_switches
from spotlight.scene_graph._scene import SceneGraph, graph_from_instances

__all__ = [
    "FORMAT",
    "LAMP_LABELS",
    "SCANNET200_SUBSET",
    "SCHEMA_VERSION",
    "SWITCH_LABELS",
    "AttributeValue",
    "ControlEvidence",
    "InstancePredictions",
    "NodeKind",
    "NodeState",
    "OrientedBox",
    "RegisterConfig",
    "Relation",
    "RelationKind",
    "SceneGraph",
    "SceneNode",
    "SupportsDetect",
    "add_spatial_relations",
    "atomic_write_text",
    "graph_from_instances",
    "kind_from_label",
    "read_instance_predictions",
    "read_label_mapping",
    "register_switches",
]
