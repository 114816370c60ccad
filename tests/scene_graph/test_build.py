from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.errors import InvalidInputError
from spotlight.scene_graph import NodeKind, SceneGraph
from spotlight.scene_graph._build import (
    SCANNET200_SUBSET,
    read_instance_predictions,
    read_label_mapping,
)


def _scene(
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Three blobs: a cabinet, a lamp and a switch, plus background points."""
    centres = np.array([[1.0, 0.0, 0.5], [3.0, 1.0, 1.5], [0.0, 2.0, 1.2]])
    sizes = np.array([[0.8, 0.4, 1.0], [0.3, 0.3, 0.5], [0.02, 0.08, 0.08]])
    pts, ids = [], []
    for k, (c, s) in enumerate(zip(centres, sizes, strict=True)):
        pts.append(c + rng.uniform(-0.5, 0.5, size=(300, 3)) * s)
        ids += [k] * 300
    pts.append(rng.uniform(-1, 5, size=(100, 3)))
    ids += [-1] * 100
    points = np.concatenate(pts)
    inst = np.asarray(ids)
    masks = np.stack([inst == k for k in range(3)])
    colors = rng.integers(0, 256, size=(len(points), 3)).astype(np.uint8)
    return points, colors, masks, np.array([7, 28, 232]), np.array([0.9, 0.8, 0.3])


def test_from_instances(rng: np.random.Generator) -> None:
    points, colors, masks, labels, scores = _scene(rng)
    g = SceneGraph.from_instances(points, colors, masks, labels, scores, SCANNET200_SUBSET)
    assert [n.label for n in g] == ["cabinet", "lamp", "light switch"]
    assert [n.kind for n in g] == [NodeKind.OBJECT, NodeKind.LAMP, NodeKind.SWITCH]
    lamp = g.node("instance_0001")
    np.testing.assert_allclose(lamp.centroid, [3.0, 1.0, 1.5], atol=0.03)
    assert lamp.state is None
    assert lamp.confidence == pytest.approx(0.8)
    assert lamp.class_id == 28
    assert lamp.attributes["n_points"] == 300
    assert lamp.box is not None
    np.testing.assert_allclose(np.sort(lamp.box.extent), [0.3, 0.3, 0.5], atol=0.03)
    assert lamp.provenance == "instance_segmentation"
    assert g.relations() == []
    kept = SceneGraph.from_instances(
        points, None, list(masks), labels, scores, SCANNET200_SUBSET, min_score=0.5
    )
    assert [n.id for n in kept] == ["instance_0000", "instance_0001"]


def test_label_names_as_sequence(rng: np.random.Generator) -> None:
    points, colors, masks, _, scores = _scene(rng)
    g = SceneGraph.from_instances(
        points, colors, masks, np.array([0, 1, 2]), scores, ["sofa", "lamp", "switch"]
    )
    assert [n.kind for n in g] == [NodeKind.OBJECT, NodeKind.LAMP, NodeKind.SWITCH]


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("short-mask", "instance 1 has a mask of shape"),
        ("unknown-label", "instance 2 has class id 999"),
        ("empty", "instance 0 is empty"),
        ("labels-length", "labels"),
        ("scores-length", "scores"),
        ("bad-score", "instance 1 has score"),
        ("colors", "colors"),
        ("non-binary", "instance 0: mask must be bool"),
    ],
    ids=lambda x: str(x),
)
def test_bad_instances(rng: np.random.Generator, case: str, match: str) -> None:
    points, colors, masks, labels, scores = _scene(rng)
    m: object = masks
    if case == "short-mask":
        m = [masks[0], masks[1][:-1], masks[2]]
    elif case == "unknown-label":
        labels = np.array([7, 28, 999])
    elif case == "empty":
        masks = masks.copy()
        masks[0] = False
        m = masks
    elif case == "labels-length":
        labels = labels[:2]
    elif case == "scores-length":
        scores = scores[:2]
    elif case == "bad-score":
        scores = np.array([0.5, 1.5, 0.5])
    elif case == "colors":
        colors = colors[:10]
    elif case == "non-binary":
        m = [masks[0].astype(int) * 2, masks[1], masks[2]]
    with pytest.raises(InvalidInputError, match=match):
        SceneGraph.from_instances(points, colors, m, labels, scores, SCANNET200_SUBSET)


def _write_predictions(
    folder: Path, masks: np.ndarray, labels: np.ndarray, scores: np.ndarray
) -> Path:
    (folder / "pred_mask").mkdir()
    lines = []
    for i, (m, c, s) in enumerate(zip(masks, labels, scores, strict=True)):
        rel = f"pred_mask/{i:03d}.txt"
        np.savetxt(folder / rel, m.astype(int), fmt="%d")
        lines.append(f"{rel} {c} {s}")
    path = folder / "predictions.txt"
    path.write_text("\n".join(lines) + "\n\n")
    return path


def test_read_predictions_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    points, colors, masks, labels, scores = _scene(rng)
    path = _write_predictions(tmp_path, masks, labels, scores)
    pred = read_instance_predictions(path, n_points=len(points))
    np.testing.assert_array_equal(pred.masks, masks)
    np.testing.assert_array_equal(pred.labels, labels)
    np.testing.assert_allclose(pred.scores, scores)
    assert pred.mask_files == ("pred_mask/000.txt", "pred_mask/001.txt", "pred_mask/002.txt")
    g = SceneGraph.from_instances(
        points, colors, pred.masks, pred.labels, pred.scores, SCANNET200_SUBSET
    )
    assert len(g) == 3


@pytest.mark.parametrize(
    ("content", "mask", "match"),
    [
        ("pred_mask/000.txt 28", None, "line 1: expected"),
        ("pred_mask/000.txt lamp 0.5", None, "class id must be an integer"),
        ("pred_mask/000.txt 28 7", None, "score must be in"),
        ("pred_mask/missing.txt 28 0.5", None, "cannot read mask file"),
        ("pred_mask/000.txt 28 0.5", "0\n2\n1\n", "one 0/1 value"),
        ("pred_mask/000.txt 28 0.5", "0\n1\n", "has 2 values, expected 3"),
    ],
    ids=["fields", "label", "score", "missing-mask", "non-binary", "length"],
)
def test_bad_predictions(tmp_path: Path, content: str, mask: str | None, match: str) -> None:
    (tmp_path / "pred_mask").mkdir()
    (tmp_path / "pred_mask" / "000.txt").write_text(mask if mask is not None else "0\n1\n1\n")
    p = tmp_path / "predictions.txt"
    p.write_text(content + "\n")
    with pytest.raises(InvalidInputError, match=match):
        read_instance_predictions(p, n_points=3)


@settings(max_examples=50, deadline=None)
@given(st.text(max_size=80))
def test_arbitrary_predictions_text(tmp_path_factory: pytest.TempPathFactory, text: str) -> None:
    folder = tmp_path_factory.mktemp("p")
    p = folder / "predictions.txt"
    p.write_text(text, encoding="utf-8")
    try:
        pred = read_instance_predictions(p)
    except InvalidInputError:
        return
    assert pred.masks.shape[0] == len(pred.labels) == len(pred.scores)


def test_read_label_mapping(tmp_path: Path) -> None:
    p = tmp_path / "map.csv"
    p.write_text("id,category\n28,lamp\n232,light switch\n")
    assert read_label_mapping(p) == {28: "lamp", 232: "light switch"}
    p.write_text("id,category\nx,lamp\n")
    with pytest.raises(InvalidInputError) as err:
        read_label_mapping(p)
    assert err.value.argument == "path"
    p.write_text("idx,name\n1,lamp\n")
    with pytest.raises(InvalidInputError) as err:
        read_label_mapping(p)
    assert err.value.argument == "path"  # a file without the needed columns
