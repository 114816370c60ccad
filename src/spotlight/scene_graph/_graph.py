"""The in-memory scene graph: typed records on a networkx ``MultiDiGraph`` that always stays valid.

Persistence and building from a scan sit beside it, not inside it: ``_io`` and ``_build``
work on :class:`SceneGraphCore`, and the public :class:`~spotlight.scene_graph.SceneGraph`
(``_scene``) adds them as thin methods.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from typing import Any, TypeVar

import networkx as nx

from spotlight._checks import as_array, check_positive_int
from spotlight.errors import InvalidInputError
from spotlight.scene_graph._graph_ops import (
    as_node_kind,
    as_relation_kind,
    check_controls,
    check_new_nodes,
    check_relation,
    controls_neighbours,
    incident,
    merge_relations,
    nearest_nodes,
    replaced_node,
)
from spotlight.scene_graph._records import (
    AttributeValue,
    ControlEvidence,
    NodeKind,
    NodeState,
    Relation,
    RelationKind,
    SceneNode,
)

__all__ = ["SceneGraphCore"]

logger = logging.getLogger(__name__)

_G = TypeVar("_G", bound="SceneGraphCore")


class SceneGraphCore:
    """The in-memory scene graph ``G = (V, E)``; :class:`~spotlight.scene_graph.SceneGraph` is its public face.

    Every mutation keeps the graph valid: node ids are unique, every edge joins two existing
    nodes, ``controls`` edges run from a switch to a lamp, and there is at most one edge per
    ``(source, target, kind)``. Records are immutable; ``update_node`` replaces them.
    """

    def __init__(self, nodes: Iterable[SceneNode] = (), relations: Iterable[Relation] = ()) -> None:
        """Create a graph, optionally from nodes and then relations (validated one by one)."""
        self._g: nx.MultiDiGraph = nx.MultiDiGraph()
        self.metadata: dict[str, AttributeValue] = {}
        for n in nodes:
            self.add_node(n)
        for r in relations:
            self._add_relation_record(r)

    # ------------------------------------------------------------------ basic protocol
    def __len__(self) -> int:
        return int(self._g.number_of_nodes())

    def __contains__(self, node_id: object) -> bool:
        return bool(self._g.has_node(node_id))

    def __iter__(self) -> Iterator[SceneNode]:
        for _, data in self._g.nodes(data="record"):
            yield data

    def __repr__(self) -> str:
        kinds = dict(Counter(n.kind.value for n in self))
        return f"{type(self).__name__}({len(self)} nodes {kinds}, {self._g.number_of_edges()} relations)"

    def copy(self: _G) -> _G:
        """An independent copy (records are immutable and shared)."""
        out = type(self)()
        out._g = self._g.copy()
        out.metadata = dict(self.metadata)
        return out

    @property
    def nx_graph(self) -> nx.MultiDiGraph:
        """A read-only view of the underlying networkx graph.

        Node attribute ``record``, edge attribute ``record``; edge keys are the relation kinds.
        """
        return nx.restricted_view(self._g, [], [])

    # ------------------------------------------------------------------ nodes
    def node(self, node_id: str) -> SceneNode:
        """The node with ``node_id``.

        Raises:
            InvalidInputError: If there is none.
        """
        try:
            rec: SceneNode = self._g.nodes[node_id]["record"]
        except (KeyError, TypeError):
            raise InvalidInputError(
                f"node_id: no node {node_id!r} in the graph", argument="node_id"
            ) from None
        return rec

    def add_node(self, node: SceneNode) -> None:
        """Add a node.

        Raises:
            InvalidInputError: If ``node`` is not a SceneNode or its id is already used.
        """
        if not isinstance(node, SceneNode):
            raise InvalidInputError(
                f"node: expected a SceneNode, got {type(node).__name__}", argument="node"
            )
        if node.id in self._g:
            raise InvalidInputError(f"node: duplicate id {node.id!r}", argument="node")
        self._g.add_node(node.id, record=node)

    def add_nodes(self, nodes: Iterable[SceneNode]) -> None:
        """Add several nodes; on a bad one nothing is added.

        Raises:
            InvalidInputError: For a duplicate id (in the graph or among ``nodes``).
        """
        batch = list(nodes)
        check_new_nodes(batch, self._g)
        self._g.add_nodes_from((n.id, {"record": n}) for n in batch)

    def update_node(self, node_id: str, **changes: Any) -> SceneNode:
        """Replace fields of a node (``id`` cannot change) and return the new record.

        Raises:
            InvalidInputError: For an unknown node or field, an id change, or an invalid value;
                if the new kind breaks a ``controls`` edge.
        """
        old = self.node(node_id)
        new = replaced_node(old, changes)
        if new.kind != old.kind:
            for r in incident(self._g, node_id, RelationKind.CONTROLS):
                check_controls(
                    new if r.source == node_id else self.node(r.source),
                    new if r.target == node_id else self.node(r.target),
                )
        self._g.nodes[node_id]["record"] = new
        return new

    def set_state(self, node_id: str, state: NodeState) -> SceneNode:
        """Set a node's state (``"on"``/``"off"``/``None`` for lamps and switches)."""
        return self.update_node(node_id, state=state)

    def remove_node(self, node_id: str) -> SceneNode:
        """Remove a node and every relation touching it; return the removed record."""
        rec = self.node(node_id)
        self._g.remove_node(node_id)
        return rec

    def nodes(
        self, *, kind: NodeKind | str | None = None, label: str | None = None
    ) -> list[SceneNode]:
        """Nodes in insertion order, optionally of one ``kind`` and/or ``label`` (any case)."""
        k = None if kind is None else as_node_kind(kind)
        lab = None if label is None else label.strip().lower()
        return [
            n
            for n in self
            if (k is None or n.kind is k) and (lab is None or n.label.lower() == lab)
        ]

    def lamps(self) -> list[SceneNode]:
        """All lamp nodes."""
        return self.nodes(kind=NodeKind.LAMP)

    def switches(self) -> list[SceneNode]:
        """All switch nodes."""
        return self.nodes(kind=NodeKind.SWITCH)

    def nearest(
        self,
        point: Any,
        *,
        k: int = 1,
        kind: NodeKind | str | None = None,
        label: str | None = None,
        max_distance: float | None = None,
    ) -> list[SceneNode]:
        """The ``k`` nodes whose :attr:`SceneNode.position` is closest to a world point.

        Args:
            point: (3,) world-frame point, metres.
            k: How many to return at most.
            kind: Only nodes of this kind.
            label: Only nodes with this class label.
            max_distance: Only nodes within this distance (m).

        Returns:
            Up to ``k`` nodes sorted by distance (ties by insertion order); empty if none match.
        """
        p = as_array("point", point, (3,))
        check_positive_int("k", k)
        return nearest_nodes(self.nodes(kind=kind, label=label), p, k, max_distance)

    # ------------------------------------------------------------------ relations
    def add_relation(
        self,
        source: str,
        target: str,
        kind: RelationKind | str,
        *,
        evidence: Sequence[ControlEvidence] = (),
        confidence: float = 1.0,
        attributes: dict[str, AttributeValue] | None = None,
    ) -> Relation:
        """Add (or extend) the edge ``source --kind--> target`` and return its record.

        Adding a relation that exists appends ``evidence`` to it and keeps the higher confidence.

        Raises:
            InvalidInputError: For a missing node, a self-loop, or a ``controls`` edge that does
                not run from a switch to a lamp.
        """
        rel = Relation(
            source, target, as_relation_kind(kind), tuple(evidence), confidence, attributes or {}
        )
        old = self.relation(source, target, rel.kind) if source in self and target in self else None
        rel = merge_relations(old, rel)
        self._add_relation_record(rel)
        return rel

    def _add_relation_record(self, rel: Relation) -> None:
        """Add a validated relation record (a ``controls`` edge must run switch -> lamp)."""
        rel = check_relation(rel, self._g)
        if rel.kind is RelationKind.CONTROLS:
            check_controls(self.node(rel.source), self.node(rel.target))
        self._g.add_edge(rel.source, rel.target, key=rel.kind.value, record=rel)

    def relation(self, source: str, target: str, kind: RelationKind | str) -> Relation | None:
        """The relation ``source --kind--> target``, or ``None`` when there is none."""
        data = self._g.get_edge_data(source, target, key=as_relation_kind(kind).value)
        return None if data is None else data["record"]

    def remove_relation(self, source: str, target: str, kind: RelationKind | str) -> Relation:
        """Remove one relation and return it.

        Raises:
            InvalidInputError: If it does not exist.
        """
        rel = self.relation(source, target, kind)
        if rel is None:
            raise InvalidInputError(
                f"kind: no {as_relation_kind(kind).value!r} relation {source!r} -> {target!r}",
                argument="kind",
            )
        self._g.remove_edge(source, target, key=rel.kind.value)
        return rel

    def relations(self, kind: RelationKind | str | None = None) -> list[Relation]:
        """All relations, optionally of one kind."""
        k = None if kind is None else as_relation_kind(kind)
        return [r for _, _, r in self._g.edges(data="record") if k is None or r.kind is k]

    def lamps_controlled_by(self, switch_id: str) -> list[SceneNode]:
        """Lamps with a ``controls`` edge from ``switch_id`` (sorted by id)."""
        self.node(switch_id)
        return [self.node(i) for i in controls_neighbours(self._g, switch_id, outgoing=True)]

    def switches_controlling(self, lamp_id: str) -> list[SceneNode]:
        """Switches with a ``controls`` edge to ``lamp_id`` (sorted by id)."""
        self.node(lamp_id)
        return [self.node(i) for i in controls_neighbours(self._g, lamp_id, outgoing=False)]

    def wiring(self) -> set[tuple[str, str]]:
        """All ``controls`` edges as ``(switch_id, lamp_id)`` pairs."""
        return {(r.source, r.target) for r in self.relations(RelationKind.CONTROLS)}

    def clear_relations(self, kind: RelationKind | str | None = None) -> int:
        """Remove all relations (of one kind); return how many were removed."""
        rels = self.relations(kind)
        for r in rels:
            self._g.remove_edge(r.source, r.target, key=r.kind.value)
        return len(rels)
