"""The public :class:`SceneGraph`: the in-memory graph plus persistence and building from a scan.

The graph logic lives in ``_graph`` and knows nothing of files; ``_io`` (documents, JSON,
GraphML) and ``_build`` (instance segmentation) work on that core. This module sits above all
three, so the public methods are thin and no module imports another that imports it back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any

from spotlight.scene_graph._build import nodes_from_instances
from spotlight.scene_graph._graph import SceneGraphCore
from spotlight.scene_graph._io import (
    graph_from_document,
    graph_to_document,
    read_json,
    scenefun3d_records,
    write_graphml,
    write_json,
)

__all__ = ["SceneGraph"]


class SceneGraph(SceneGraphCore):
    """A scene graph ``G = (V, E)`` of typed :class:`SceneNode` and :class:`Relation` records.

    Every mutation keeps the graph valid: node ids are unique, every edge joins two existing
    nodes, ``controls`` edges run from a switch to a lamp, and there is at most one edge per
    ``(source, target, kind)``. Records are immutable; ``update_node`` replaces them.

    Examples:
        >>> from spotlight.scene_graph import SceneNode
        >>> g = SceneGraph()
        >>> g.add_node(SceneNode("sw", "light switch", [0, 0, 1]))
        >>> g.add_node(SceneNode("lamp", "lamp", [2, 0, 1]))
        >>> _ = g.add_relation("sw", "lamp", "controls")
        >>> [n.id for n in g.lamps_controlled_by("sw")]
        ['lamp']
    """

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """The versioned node-link document (JSON-ready: arrays as lists)."""
        return graph_to_document(self)

    @classmethod
    def from_dict(cls, document: Any) -> SceneGraph:
        """Inverse of :meth:`to_dict` (older schema versions are migrated).

        Raises:
            InvalidInputError: For another schema, an unknown version or invalid content.
        """
        return graph_from_document(document, cls)

    def to_json(self, path: str | PathLike[str], *, indent: int | None = None) -> None:
        """Write the graph as JSON, atomically (temp file in the same folder + rename)."""
        write_json(self, path, indent=indent)

    @classmethod
    def from_json(cls, path: str | PathLike[str]) -> SceneGraph:
        """Read a graph written by :meth:`to_json`.

        Raises:
            InvalidInputError: For a missing/unreadable file, invalid JSON, another schema
                version (newer than this library) or invalid content.
        """
        return read_json(path, cls)

    def to_graphml(self, path: str | PathLike[str]) -> None:
        """Export to GraphML through networkx, written atomically.

        Vectors are flattened to ``*_x/_y/_z`` attributes, primitives and evidence are JSON strings.
        """
        write_graphml(self, path)

    def to_scenefun3d(self, *, visit_id: str = "") -> dict[str, Any]:
        """SceneFun3D-style records of every node with motion primitives.

        Returns:
            ``{"visit_id", "annotations": [{"annot_id", "label", ...}], "motions":
            [{"annot_id", "motion_type", "motion_dir", "motion_origin", "label"}]}``.
        """
        return scenefun3d_records(self, visit_id=visit_id)

    # ------------------------------------------------------------------ building
    @classmethod
    def from_instances(
        cls,
        points: Any,
        colors: Any,
        instance_masks: Any,
        labels: Any,
        scores: Any,
        label_names: Mapping[int, str] | Sequence[str],
        *,
        min_score: float = 0.0,
        id_prefix: str = "instance_",
        gravity_aligned: bool = True,
    ) -> SceneGraph:
        """Build a scene graph from per-instance point masks (Mask3D / OpenMask3D output).

        Each kept instance becomes a node with its class label, the centroid of its points, an
        oriented box, its score as confidence, the mean colour (``attributes["color_r/g/b"]``, 0-255)
        and the point count (``attributes["n_points"]``). Lamps and switches start with state
        ``None`` (unknown). No pose is set: small elements get theirs from
        :func:`register_switches` or from interaction.

        Args:
            points: (N, 3) float world-frame scan points, metres.
            colors: (N, 3) colours (uint8 0-255 or float 0-1), or ``None``.
            instance_masks: (M, N) bool, or a sequence of M (N,) bool/0-1 masks.
            labels: (M,) integer class ids.
            scores: (M,) scores in [0, 1].
            label_names: ``class id -> name`` mapping, or a sequence indexed by class id.
            min_score: Instances scoring below this are skipped.
            id_prefix: Node ids are ``f"{id_prefix}{i:04d}"`` with ``i`` the instance's index.
            gravity_aligned: Boxes keep world z up (only yaw is fitted).

        Returns:
            A :class:`SceneGraph` without relations.

        Raises:
            InvalidInputError: For a mask whose length differs from the point count, an unknown
                class id or an empty instance (the message names the instance), or mismatched
                ``labels``/``scores`` lengths.
        """
        nodes = nodes_from_instances(
            points,
            colors,
            instance_masks,
            labels,
            scores,
            label_names,
            min_score=min_score,
            id_prefix=id_prefix,
            gravity_aligned=gravity_aligned,
        )
        return cls(nodes)
