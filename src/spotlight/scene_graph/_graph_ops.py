"""Pure helpers of :class:`~spotlight.scene_graph._graph.SceneGraphCore`: checks and queries.

Each validates records or reads a networkx ``MultiDiGraph`` (node attribute ``record``, edge key
the relation kind) without changing it, so the graph class keeps only its state and edits.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Container, Mapping, Sequence
from typing import Any

import networkx as nx
import numpy as np

from spotlight._checks import check_positive
from spotlight._typing import Vec3
from spotlight.errors import InvalidInputError
from spotlight.scene_graph._records import NodeKind, Relation, RelationKind, SceneNode

__all__ = [
    "as_node_kind",
    "as_relation_kind",
    "check_controls",
    "check_new_nodes",
    "check_relation",
    "controls_neighbours",
    "incident",
    "merge_relations",
    "nearest_nodes",
    "replaced_node",
]

_NODE_FIELDS = frozenset(f.name for f in dataclasses.fields(SceneNode))


def as_node_kind(kind: NodeKind | str) -> NodeKind:
    """``kind`` as a :class:`NodeKind`.

    Raises:
        InvalidInputError: Naming ``kind`` for an unknown one.
    """
    try:
        return NodeKind(kind)
    except ValueError as exc:
        raise InvalidInputError(
            f"kind: expected one of {[k.value for k in NodeKind]}, got {kind!r}", argument="kind"
        ) from exc


def as_relation_kind(kind: RelationKind | str) -> RelationKind:
    """``kind`` as a :class:`RelationKind`.

    Raises:
        InvalidInputError: Naming ``kind`` for an unknown one.
    """
    try:
        return RelationKind(kind)
    except ValueError as exc:
        raise InvalidInputError(
            f"kind: expected one of {[k.value for k in RelationKind]}, got {kind!r}",
            argument="kind",
        ) from exc


def check_new_nodes(batch: Sequence[Any], existing: Container[str]) -> None:
    """Check that ``batch`` holds SceneNodes with ids new to ``existing`` and to each other.

    Raises:
        InvalidInputError: Naming ``nodes`` for a non-node or a duplicate id.
    """
    seen: set[str] = set()
    for n in batch:
        if not isinstance(n, SceneNode):
            raise InvalidInputError("nodes: expected SceneNode items", argument="nodes")
        if n.id in existing or n.id in seen:
            raise InvalidInputError(f"nodes: duplicate id {n.id!r}", argument="nodes")
        seen.add(n.id)


def replaced_node(old: SceneNode, changes: Mapping[str, Any]) -> SceneNode:
    """``old`` with the fields in ``changes`` replaced (validated by :class:`SceneNode`).

    Raises:
        InvalidInputError: Naming ``changes`` for an unknown field or an id change; or the
            record's own error for an invalid value.
    """
    unknown = set(changes) - _NODE_FIELDS
    if unknown:
        raise InvalidInputError(
            f"changes: unknown node fields {sorted(unknown)}", argument="changes"
        )
    if "id" in changes and changes["id"] != old.id:
        raise InvalidInputError("changes: a node's id cannot change", argument="changes")
    return dataclasses.replace(old, **changes)


def check_controls(source: SceneNode, target: SceneNode) -> None:
    """Check that a ``controls`` edge ``source -> target`` runs from a switch to a lamp.

    Raises:
        InvalidInputError: Naming ``kind`` otherwise.
    """
    if source.kind is not NodeKind.SWITCH or target.kind is not NodeKind.LAMP:
        raise InvalidInputError(
            f"kind: 'controls' runs switch -> lamp, got {source.kind.value} {source.id!r} -> "
            f"{target.kind.value} {target.id!r}",
            argument="kind",
        )


def check_relation(rel: Any, existing: Container[str]) -> Relation:
    """Check that ``rel`` is a Relation between two different nodes of ``existing``.

    Raises:
        InvalidInputError: Naming ``relations``, ``source`` or ``target``.
    """
    if not isinstance(rel, Relation):
        raise InvalidInputError("relations: expected Relation items", argument="relations")
    for end in ("source", "target"):
        nid = getattr(rel, end)
        if nid not in existing:
            raise InvalidInputError(
                f"{end}: no node {nid!r} in the graph (add the node first)", argument=end
            )
    if rel.source == rel.target:
        raise InvalidInputError(
            f"target: a relation cannot join {rel.source!r} to itself", argument="target"
        )
    return rel


def merge_relations(old: Relation | None, new: Relation) -> Relation:
    """``new`` extended by an existing ``old`` edge: evidence appended, higher confidence kept."""
    if old is None:
        return new
    return dataclasses.replace(
        new,
        evidence=old.evidence + new.evidence,
        confidence=max(old.confidence, new.confidence),
        attributes={**old.attributes, **new.attributes},
    )


def incident(g: nx.MultiDiGraph, node_id: str, kind: RelationKind) -> list[Relation]:
    """Relations of ``kind`` leaving ``node_id``, then those entering it."""
    out = [
        r for _, _, key, r in g.out_edges(node_id, keys=True, data="record") if key == kind.value
    ]
    out += [
        r for _, _, key, r in g.in_edges(node_id, keys=True, data="record") if key == kind.value
    ]
    return out


def controls_neighbours(g: nx.MultiDiGraph, node_id: str, *, outgoing: bool) -> list[str]:
    """Sorted ids at the other end of the ``controls`` edges leaving (or entering) ``node_id``."""
    key = RelationKind.CONTROLS.value
    if outgoing:
        return sorted(t for _, t, k in g.out_edges(node_id, keys=True) if k == key)
    return sorted(s for s, _, k in g.in_edges(node_id, keys=True) if k == key)


def nearest_nodes(
    candidates: Sequence[SceneNode], point: Vec3, k: int, max_distance: float | None
) -> list[SceneNode]:
    """Up to ``k`` of ``candidates`` closest to the (3,) float64 world ``point`` (m), within ``max_distance``.

    Sorted by distance, ties by order in ``candidates``; empty if none match (``max_distance``
    is then not checked).

    Raises:
        InvalidInputError: Naming ``max_distance`` for a negative or non-finite one.
    """
    if not candidates:
        return []
    pos = np.stack([n.position for n in candidates])
    d = np.linalg.norm(pos - point, axis=1)
    order = np.argsort(d, kind="stable")[:k]
    if max_distance is not None:
        r = check_positive("max_distance", max_distance, allow_zero=True)
        order = order[d[order] <= r]
    return [candidates[int(i)] for i in order]
