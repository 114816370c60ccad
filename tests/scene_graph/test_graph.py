from __future__ import annotations

import numpy as np
import pytest

from spotlight.errors import InvalidInputError
from spotlight.scene_graph import (
    ControlEvidence,
    NodeKind,
    OrientedBox,
    RelationKind,
    SceneGraph,
    SceneNode,
)
from spotlight.scene_graph._build import add_spatial_relations
from spotlight.scene_graph._records import kind_from_label
from spotlight.types import ElementPose, MotionPrimitive


def _graph() -> SceneGraph:
    g = SceneGraph()
    g.add_node(
        SceneNode("sw_a", "light switch", [0.0, 0.0, 1.2], pose=ElementPose([0, 0, 1.2], [1, 0, 0]))
    )
    g.add_node(SceneNode("sw_b", "light switch", [3.0, 0.0, 1.2]))
    g.add_node(SceneNode("lamp_1", "lamp", [1.0, 1.0, 1.5]))
    g.add_node(SceneNode("lamp_2", "ceiling light", [2.0, 2.0, 2.5], state="off"))
    g.add_node(SceneNode("table", "table", [1.0, 1.0, 0.4]))
    return g


@pytest.mark.parametrize(
    ("label", "kind"),
    [
        ("lamp", NodeKind.LAMP),
        ("Light Switch", NodeKind.SWITCH),
        ("door", NodeKind.DOOR),
        ("drawer", NodeKind.DRAWER),
        ("sofa", NodeKind.OBJECT),
    ],
    ids=["lamp", "switch", "door", "drawer", "object"],
)
def test_kind_from_label(label: str, kind: NodeKind) -> None:
    assert kind_from_label(label) is kind
    assert SceneNode("x", label, [0, 0, 0]).kind is kind


def test_explicit_kind_overrides_label() -> None:
    n = SceneNode("x", "glowing orb", [0, 0, 0], kind="lamp")
    assert n.kind is NodeKind.LAMP


@pytest.mark.parametrize(
    ("label", "state"),
    [
        ("lamp", "dim"),
        ("light switch", 0.5),
        ("chair", "on"),
        ("door", "open"),
        ("door", float("nan")),
    ],
    ids=["lamp-dim", "switch-float", "object-on", "door-str", "door-nan"],
)
def test_bad_state_rejected(label: str, state: object) -> None:
    with pytest.raises(InvalidInputError) as err:
        SceneNode("x", label, [0, 0, 0], state=state)  # type: ignore[arg-type]
    assert err.value.argument == "state"


def test_door_angle_state() -> None:
    assert SceneNode("d", "door", [0, 0, 0], state=0.7).state == pytest.approx(0.7)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"id": ""},
        {"label": ""},
        {"centroid": [0, 0]},
        {"centroid": [0, 0, np.nan]},
        {"confidence": 1.5},
        {"primitives": ("push",)},
        {"attributes": {"a": [1]}},
        {"class_id": 1.5},
    ],
    ids=[
        "empty-id",
        "empty-label",
        "short-centroid",
        "nan-centroid",
        "confidence",
        "primitives",
        "attr-list",
        "class-float",
    ],
)
def test_bad_node_fields(kwargs: dict[str, object]) -> None:
    base: dict[str, object] = {"id": "x", "label": "chair", "centroid": [0, 0, 0]}
    base.update(kwargs)
    with pytest.raises(InvalidInputError):
        SceneNode(**base)  # type: ignore[arg-type]


def test_duplicate_id_rejected() -> None:
    g = _graph()
    with pytest.raises(InvalidInputError) as err:
        g.add_node(SceneNode("lamp_1", "lamp", [0, 0, 0]))
    assert err.value.argument == "node"
    with pytest.raises(InvalidInputError) as err:
        g.add_nodes([SceneNode("new", "lamp", [0, 0, 0]), SceneNode("new", "lamp", [0, 0, 0])])
    assert err.value.argument == "nodes"  # a duplicate id
    assert "new" not in g  # the batch is all-or-nothing


def test_queries() -> None:
    g = _graph()
    assert [n.id for n in g.lamps()] == ["lamp_1", "lamp_2"]
    assert [n.id for n in g.switches()] == ["sw_a", "sw_b"]
    assert [n.id for n in g.nodes(label="TABLE")] == ["table"]
    assert [n.id for n in g.nearest([2.9, 0.1, 1.0])] == ["sw_b"]
    assert [n.id for n in g.nearest([0, 0, 0], k=2, kind="lamp")] == ["lamp_1", "lamp_2"]
    assert g.nearest([0, 0, 0], kind="door") == []
    assert g.nearest([10, 10, 10], max_distance=1.0) == []
    with pytest.raises(InvalidInputError) as err:
        g.nearest([0, 0, 0], k=0)
    assert err.value.argument == "k"
    with pytest.raises(InvalidInputError) as err:
        g.node("missing")
    assert err.value.argument == "node_id"


def test_controls_edges_and_queries() -> None:
    g = _graph()
    ev = ControlEvidence("op-0001", "f0", "f1", "off_to_on", 0.9)
    g.add_relation("sw_a", "lamp_1", "controls", evidence=[ev])
    g.add_relation("sw_a", "lamp_2", "controls")
    g.add_relation("sw_b", "lamp_2", RelationKind.CONTROLS)
    assert [n.id for n in g.lamps_controlled_by("sw_a")] == ["lamp_1", "lamp_2"]
    assert [n.id for n in g.switches_controlling("lamp_2")] == ["sw_a", "sw_b"]
    assert g.wiring() == {("sw_a", "lamp_1"), ("sw_a", "lamp_2"), ("sw_b", "lamp_2")}
    # adding again merges evidence
    ev2 = ControlEvidence("op-0002", "f1", "f2", "on_to_off", 0.8)
    rel = g.add_relation("sw_a", "lamp_1", "controls", evidence=[ev2], confidence=0.5)
    assert rel.evidence == (ev, ev2)
    assert rel.confidence == 1.0
    assert len(g.relations("controls")) == 3
    g.remove_relation("sw_a", "lamp_1", "controls")
    assert ("sw_a", "lamp_1") not in g.wiring()
    with pytest.raises(InvalidInputError) as err:
        g.remove_relation("sw_a", "lamp_1", "controls")
    assert err.value.argument == "kind"


@pytest.mark.parametrize(
    ("source", "target", "kind", "match"),
    [
        ("sw_a", "missing", "controls", "target"),
        ("missing", "lamp_1", "near", "source"),
        ("lamp_1", "sw_a", "controls", "switch -> lamp"),
        ("table", "lamp_1", "controls", "switch -> lamp"),
        ("sw_a", "sw_a", "near", "itself"),
        ("sw_a", "lamp_1", "powers", "kind"),
    ],
    ids=["missing-target", "missing-source", "reversed", "object-source", "self-loop", "bad-kind"],
)
def test_invalid_relations(source: str, target: str, kind: str, match: str) -> None:
    g = _graph()
    with pytest.raises(InvalidInputError, match=match):
        g.add_relation(source, target, kind)
    assert g.relations() == []


def test_remove_node_drops_edges() -> None:
    g = _graph()
    g.add_relation("sw_a", "lamp_1", "controls")
    g.remove_node("lamp_1")
    assert "lamp_1" not in g
    assert g.relations() == []
    assert g.lamps_controlled_by("sw_a") == []


def test_update_node_and_state() -> None:
    g = _graph()
    prim = MotionPrimitive("translation", [1, 0, 0], [0, 0, 1.2], "push")
    new = g.update_node("sw_a", primitives=(prim,), confidence=0.8)
    assert g.node("sw_a") is new
    assert new.primitives == (prim,)
    assert g.set_state("lamp_1", "on").state == "on"
    with pytest.raises(InvalidInputError) as err:
        g.set_state("lamp_1", "bright")  # type: ignore[arg-type]
    assert err.value.argument == "state"
    assert g.node("lamp_1").state == "on"  # unchanged after the failed update
    with pytest.raises(InvalidInputError) as err:
        g.update_node("lamp_1", id="other")
    assert err.value.argument == "changes"
    with pytest.raises(InvalidInputError) as err:
        g.update_node("lamp_1", colour="red")
    assert err.value.argument == "changes"
    g.add_relation("sw_a", "lamp_1", "controls")
    with pytest.raises(InvalidInputError) as err:
        g.update_node("lamp_1", kind="object", label="vase", state=None)
    assert err.value.argument == "kind"
    assert g.node("lamp_1").kind is NodeKind.LAMP


def test_copy_is_independent() -> None:
    g = _graph()
    h = g.copy()
    h.add_relation("sw_a", "lamp_1", "controls")
    h.remove_node("table")
    assert g.relations() == []
    assert "table" in g


def test_nx_view_is_read_only() -> None:
    g = _graph()
    view = g.nx_graph
    assert view.number_of_nodes() == 5
    with pytest.raises(Exception, match="Frozen"):
        view.add_node("x")


def test_oriented_box(rng: np.random.Generator) -> None:
    yaw = 0.6
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    local = rng.uniform(-1, 1, size=(2000, 3)) * np.array([2.0, 0.5, 0.3])
    pts = local @ R.T + np.array([1.0, 2.0, 3.0])
    box = OrientedBox.from_points(pts)
    np.testing.assert_allclose(np.sort(box.extent), [0.6, 1.0, 4.0], atol=0.05)
    np.testing.assert_allclose(box.center, [1, 2, 3], atol=0.05)
    assert box.contains(pts).all()
    assert not box.contains(np.array([[10.0, 0, 0]]))[0]
    assert box.corners().shape == (8, 3)
    free = OrientedBox.from_points(pts, gravity_aligned=False)
    assert box.volume <= free.volume <= 1.25 * box.volume
    assert free.contains(pts, margin=1e-9).all()
    with pytest.raises(InvalidInputError) as err:
        OrientedBox.from_points(np.zeros((0, 3)))
    assert err.value.argument == "points"
    with pytest.raises(InvalidInputError) as err:
        OrientedBox([0, 0, 0], [-1, 1, 1])
    assert err.value.argument == "extent"
    with pytest.raises(InvalidInputError) as err:
        OrientedBox([0, 0, 0], [1, 1, 1], np.diag([1.0, 1.0, -1.0]))
    assert err.value.argument == "R_world_box"


def test_spatial_relations() -> None:
    g = SceneGraph()
    g.add_node(
        SceneNode("table", "table", [0, 0, 0.4], box=OrientedBox([0, 0, 0.4], [1.0, 1.0, 0.8]))
    )
    g.add_node(
        SceneNode("lamp", "lamp", [0, 0, 1.0], box=OrientedBox([0.1, 0, 1.0], [0.2, 0.2, 0.4]))
    )
    g.add_node(SceneNode("sofa", "sofa", [5, 0, 0.4], box=OrientedBox([5, 0, 0.4], [2, 1, 0.8])))
    added = add_spatial_relations(g, near_distance=1.0)
    assert g.relation("lamp", "table", "on") is not None
    assert g.relation("table", "lamp", "on") is None
    near = g.relation("lamp", "table", "near")
    assert near is not None
    assert near.attributes["distance"] == pytest.approx(0.6)
    assert g.relation("table", "lamp", "near") is not None
    assert g.relation("sofa", "table", "near") is None
    assert added == 3
    assert add_spatial_relations(g, near_distance=1.0) == 3  # replaced, not duplicated
    assert len(g.relations()) == 3
