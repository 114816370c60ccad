from __future__ import annotations

import contextlib
import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.errors import InvalidInputError
from spotlight.scene_graph import ControlEvidence, OrientedBox, SceneGraph, SceneNode
from spotlight.scene_graph._io import FORMAT, SCHEMA_VERSION, atomic_write_text
from spotlight.types import ElementPose, MotionPrimitive


def _rich_graph(n: int = 40, seed: int = 0) -> SceneGraph:
    rng = np.random.default_rng(seed)
    g = SceneGraph()
    labels = ["lamp", "light switch", "chair", "door", "drawer"]
    for i in range(n):
        lab = labels[i % len(labels)]
        is_sw = lab == "light switch"
        g.add_node(
            SceneNode(
                f"n{i}",
                lab,
                rng.normal(size=3),
                class_id=i % 7 if i % 3 else None,
                box=OrientedBox.from_points(rng.normal(size=(10, 3))) if i % 2 else None,
                pose=ElementPose(rng.normal(size=3), rng.normal(size=3)) if is_sw else None,
                primitives=(
                    MotionPrimitive(
                        "translation", rng.normal(size=3), rng.normal(size=3), "top push"
                    ),
                    MotionPrimitive("rotation", [0, 0, 1], [1, 2, 3]),
                )
                if is_sw
                else (),
                state={"lamp": "on", "door": 0.25, "drawer": None}.get(lab),
                confidence=float(rng.uniform()),
                provenance="test",
                attributes={"n_points": i, "tag": "x", "flag": True, "w": 0.5},
            )
        )
    for i in range(1, n, 5):
        g.add_relation(
            f"n{i}",
            f"n{i - 1}",
            "controls",
            evidence=[ControlEvidence(f"op-{i}", "a", "b", "off_to_on", 0.75)],
        )
    g.add_relation("n2", "n3", "near", attributes={"distance": 1.5})
    g.add_relation("n2", "n4", "on")
    g.metadata["scene"] = "unit"
    return g


def _approx_equal(a: object, b: object) -> bool:
    """Equal, floats within 1e-12 (unit vectors are re-normalised on load: last-bit changes)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_approx_equal(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_approx_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= 1e-12
    return type(a) is type(b) and a == b


def test_json_round_trip(tmp_path: Path) -> None:
    g = _rich_graph()
    path = tmp_path / "g.json"
    g.to_json(path)
    h = SceneGraph.from_json(path)
    assert [n.id for n in h] == [n.id for n in g]
    assert _approx_equal(h.to_dict(), g.to_dict())
    assert not _approx_equal(h.to_dict(), _rich_graph(seed=1).to_dict())
    assert h.wiring() == g.wiring()
    assert h.metadata == {"scene": "unit"}
    rel = h.relation("n1", "n0", "controls")
    assert rel is not None
    assert rel.evidence[0].interaction == "op-1"
    doc = json.loads(path.read_text())
    assert doc["format"] == FORMAT
    assert doc["schema_version"] == SCHEMA_VERSION
    # the document is networkx node-link data
    nxg = nx.node_link_graph(doc, edges="links")
    assert nxg.number_of_nodes() == len(g)
    assert nxg.number_of_edges() == len(g.relations())


def test_atomic_write_keeps_old_file_on_failure(tmp_path: Path) -> None:
    path = tmp_path / "g.json"
    _rich_graph(5).to_json(path)
    before = path.read_text()

    bad = _rich_graph(5)
    bad.metadata["x"] = float("nan")  # json.dumps(allow_nan=False) fails before any write
    with pytest.raises(ValueError, match="JSON"):
        bad.to_json(path)
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]  # no temp file left


def test_crash_during_write_leaves_old_graph(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "g.json"
    _rich_graph(5).to_json(path)
    before = path.read_text()

    def crash(*args: object) -> None:
        raise OSError("simulated power cut")

    monkeypatch.setattr("spotlight.scene_graph._io.os.replace", crash)
    with pytest.raises(InvalidInputError, match="power cut") as err:  # typed, cause kept
        _rich_graph(30).to_json(path)
    assert isinstance(err.value.__cause__, OSError)
    monkeypatch.undo()
    assert path.read_text() == before
    assert len(SceneGraph.from_json(path)) == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_atomic_write_text_replaces(tmp_path: Path) -> None:
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [x.name for x in tmp_path.iterdir()] == ["a.txt"]
    with pytest.raises(InvalidInputError) as err:
        atomic_write_text(tmp_path / "nope" / "a.txt", "x")
    assert err.value.argument == "path"


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.update(schema_version=SCHEMA_VERSION + 1), "newer"),
        (lambda d: d.update(schema_version=0), "version 0 is not supported"),
        (lambda d: d.update(schema_version="1"), "integer"),
        (lambda d: d.update(format="other"), "not a spotlight scene graph"),
        (lambda d: d["nodes"][0].update(centroid=[1, 2]), "nodes.0.centroid"),
        (lambda d: d["nodes"][0].update(kind="robot"), "nodes.0.kind"),
        (lambda d: d["links"][0].update(target="ghost"), "ghost"),
        (lambda d: d["nodes"].append(dict(d["nodes"][0])), "duplicate"),
        (lambda d: d["links"][0].update(key="powers"), "links.0.key"),
        (lambda d: d.update(extra=1), "extra"),
    ],
    ids=[
        "newer",
        "older",
        "version-str",
        "format",
        "centroid",
        "kind",
        "dangling",
        "dup",
        "key",
        "extra",
    ],
)
def test_bad_documents(tmp_path: Path, mutate, match: str) -> None:  # type: ignore[no-untyped-def]
    doc = _rich_graph(10).to_dict()
    mutate(doc)
    with pytest.raises(InvalidInputError, match=match):
        SceneGraph.from_dict(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InvalidInputError) as err:
        SceneGraph.from_json(path)
    assert err.value.argument == "path"


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError) as err:
        SceneGraph.from_json(tmp_path / "missing.json")
    assert err.value.argument == "path"
    p = tmp_path / "half.json"
    full = json.dumps(_rich_graph(5).to_dict())
    p.write_text(full[: len(full) // 2])
    with pytest.raises(InvalidInputError) as err:
        SceneGraph.from_json(p)
    assert err.value.argument == "path"


@settings(max_examples=60, deadline=None)
@given(
    st.recursive(
        st.none()
        | st.booleans()
        | st.integers()
        | st.floats(allow_nan=False)
        | st.text(max_size=5),
        lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=8), c, max_size=4),
        max_leaves=20,
    )
)
def test_arbitrary_documents_raise_only_invalid_input(doc: object) -> None:
    if isinstance(doc, dict):
        doc = {"format": FORMAT, "schema_version": SCHEMA_VERSION, **doc}
    with contextlib.suppress(InvalidInputError):
        SceneGraph.from_dict(doc)


def test_graphml_export(tmp_path: Path) -> None:
    g = _rich_graph()
    path = tmp_path / "g.graphml"
    g.to_graphml(path)
    x = nx.read_graphml(path, force_multigraph=True)
    assert x.number_of_nodes() == len(g)
    assert x.number_of_edges() == len(g.relations())
    n1 = g.node("n1")
    data = x.nodes["n1"]
    assert data["label"] == "light switch"
    assert data["kind"] == "switch"
    assert data["centroid_x"] == pytest.approx(n1.centroid[0])
    assert n1.pose is not None
    assert data["pose_normal_z"] == pytest.approx(n1.pose.normal[2])
    assert len(json.loads(data["primitives"])) == 2
    assert x.nodes["n0"]["state"] == "on"


def test_scenefun3d_records() -> None:
    g = _rich_graph(10)
    rec = g.to_scenefun3d(visit_id="420673")
    assert rec["visit_id"] == "420673"
    assert [a["annot_id"] for a in rec["annotations"]] == ["n1", "n6"]
    assert len(rec["motions"]) == 4
    m = rec["motions"][1]
    assert m["motion_type"] == "rot"
    assert m["motion_dir"] == [0.0, 0.0, 1.0]
    assert m["motion_origin"] == [1.0, 2.0, 3.0]
    back = MotionPrimitive.from_scenefun3d(rec["motions"][0])
    assert back.axis == pytest.approx(g.node("n1").primitives[0].axis)
    json.dumps(rec)  # JSON-ready


# -- typed errors for any file (issue 27) ----------------------------------------------------------
@pytest.mark.parametrize(
    "data",
    [
        b'{"a": "\xff\xfe"}',
        '{"format": "x"}'.encode("utf-16"),
        '{"format": "x"}'.encode("utf-32"),
        b"[" * 100_000 + b"]" * 100_000,
        b'{"a":' * 100_000 + b"1" + b"}" * 100_000,
        b'{"format": ' + b"9" * 100_000 + b"}",
        b'{"format": 1e999}',
        b'{"format": NaN}',
        b'{"format": -Infinity}',
    ],
    ids=[
        "invalid-utf8",
        "utf16",
        "utf32",
        "deep-array",
        "deep-object",
        "huge-int",
        "huge-float",
        "nan",
        "infinity",
    ],
)
def test_any_bytes_give_invalid_input_naming_path(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "g.json"
    path.write_bytes(data)
    with pytest.raises(InvalidInputError) as err:
        SceneGraph.from_json(path)
    assert err.value.argument == "path"


def test_utf8_bom_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "g.json"
    _rich_graph(5).to_json(path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert len(SceneGraph.from_json(path)) == 5


def test_writing_to_a_folder_is_typed(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    for target in (tmp_path, tmp_path / "sub"):
        with pytest.raises(InvalidInputError) as err:
            _rich_graph(5).to_json(target)
        assert err.value.argument == "path"
        with pytest.raises(InvalidInputError) as err:
            _rich_graph(5).to_graphml(target)
        assert err.value.argument == "path"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]
