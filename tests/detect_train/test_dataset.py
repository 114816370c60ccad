from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spotlight.detect.train import load_coco_dataset, load_yolo_dataset, split_dataset
from spotlight.detect.train._dataset import save_coco_json, save_yolo_dataset
from spotlight.errors import InvalidInputError

from ._helpers import write_dataset


@pytest.fixture
def data(tmp_path: Path) -> Path:
    return write_dataset(tmp_path / "ds")


def test_load_yolo(data: Path) -> None:
    ds = load_yolo_dataset(data, "train")
    assert len(ds) == 6
    assert ds.names == ("switch",)
    assert ds.report.ok
    s = ds.samples[0]
    assert (s.width, s.height) == (96, 72)
    assert np.all(s.boxes[:, 2] > s.boxes[:, 0])


def test_missing_yaml_names_resolved_path(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match=str((tmp_path / "nope.yaml").resolve())):
        load_yolo_dataset(tmp_path / "nope.yaml")


def test_split_pointing_nowhere(tmp_path: Path) -> None:
    y = tmp_path / "d.yaml"
    y.write_text("path: .\ntrain: images/none\nnames: [a]\n")
    with pytest.raises(InvalidInputError, match="does not exist") as ei:
        load_yolo_dataset(y)
    assert str((tmp_path / "images" / "none").resolve()) in str(ei.value)


BAD_LINES = {
    "columns": "0 0.5 0.5 0.2",
    "range": "0 1.5 0.5 0.2 0.2",
    "class": "3 0.5 0.5 0.2 0.2",
    "text": "0 a 0.5 0.2 0.2",
    "negative": "0 0.5 0.5 -0.2 0.2",
}


def test_every_bad_label_file_is_reported(data: Path) -> None:
    lab = data.parent / "labels" / "train"
    for i, line in enumerate(BAD_LINES.values()):
        (lab / f"{i}.txt").write_text(line + "\n")
    (lab / "orphan.txt").write_text("0 0.5 0.5 0.1 0.1\n")
    ds = load_yolo_dataset(data, "train")  # skip mode
    assert len(ds) == 1  # 6 - 5 bad
    probs = [str(i) for i in ds.report.issues]
    assert len(probs) == 6
    for i in range(5):
        assert any(f"{i}.txt:1" in p for p in probs)
    assert any("orphan.txt" in p and "no matching image" in p for p in probs)
    with pytest.raises(InvalidInputError) as ei:
        load_yolo_dataset(data, "train", on_error="raise")
    assert all(f"{i}.txt" in str(ei.value) for i in range(5))


def test_zero_usable_images_is_an_error(data: Path) -> None:
    for p in (data.parent / "labels" / "val").glob("*.txt"):
        p.write_text("9 0.5 0.5 0.1 0.1\n")
    with pytest.raises(InvalidInputError) as err:
        load_yolo_dataset(data, "val")
    assert err.value.argument == "data"


def test_unreadable_image_is_reported(data: Path) -> None:
    (data.parent / "images" / "val" / "0.png").write_bytes(b"not a png")
    ds = load_yolo_dataset(data, "val")
    assert len(ds) == 1
    assert "unreadable" in ds.report.summary()


def test_txt_list_and_single_cls(tmp_path: Path, data: Path) -> None:
    lst = data.parent / "list.txt"
    lst.write_text("images/train/0.png\nimages/train/1.png\nimages/train/1.png\n")
    cfg = {"path": str(data.parent), "train": "list.txt", "names": {0: "a", 1: "b"}}
    ds = load_yolo_dataset(cfg, single_cls=True)
    assert len(ds) == 3
    assert ds.names == ("a",)


def test_yolo_roundtrip(tmp_path: Path, data: Path) -> None:
    ds = load_yolo_dataset(data, "train")
    y = save_yolo_dataset({"train": ds}, tmp_path / "out")
    back = load_yolo_dataset(y, "train")
    assert len(back) == len(ds)
    for a, b in zip(ds.samples, back.samples, strict=True):
        np.testing.assert_allclose(a.boxes, b.boxes, atol=1e-3)


def test_coco_roundtrip(tmp_path: Path, data: Path) -> None:
    ds = load_yolo_dataset(data, "train")
    j = save_coco_json(ds, tmp_path / "coco.json")
    doc = json.loads(j.read_text())
    a = doc["annotations"][0]
    assert a["area"] == pytest.approx(a["bbox"][2] * a["bbox"][3])
    back = load_coco_dataset(j)
    assert back.names == ds.names
    assert len(back) == len(ds)
    for s, t in zip(ds.samples, back.samples, strict=True):
        np.testing.assert_allclose(s.boxes, t.boxes, atol=1e-9)


def test_coco_bad_annotations_reported(tmp_path: Path, data: Path) -> None:
    ds = load_yolo_dataset(data, "train")
    j = save_coco_json(ds, tmp_path / "coco.json")
    doc = json.loads(j.read_text())
    doc["annotations"][0]["category_id"] = 99
    doc["annotations"][1]["bbox"] = [0, 0, -5, 3]
    doc["annotations"].append(
        {"id": 999, "image_id": 12345, "category_id": 1, "bbox": [0, 0, 1, 1]}
    )
    j.write_text(json.dumps(doc))
    back = load_coco_dataset(j)
    assert len(back.report.issues) == 3
    with pytest.raises(InvalidInputError) as err:
        load_coco_dataset(j, on_error="raise")
    assert err.value.argument == "data"


def test_split_is_seeded_and_disjoint(data: Path) -> None:
    ds = load_yolo_dataset(data, "train")
    a, b = split_dataset(ds, (0.5, 0.5), seed=1)
    a2, _ = split_dataset(ds, (0.5, 0.5), seed=1)
    assert [s.image for s in a.samples] == [s.image for s in a2.samples]
    assert not {s.image for s in a.samples} & {s.image for s in b.samples}
    assert len(a) + len(b) == len(ds)
    with pytest.raises(InvalidInputError):
        split_dataset(ds, (0.5, 0.6), seed=1)


def test_real_switch_photos_load(switch_dataset: Path) -> None:
    ds = load_yolo_dataset(switch_dataset / "data.yaml", "train")
    assert len(ds) == 62
    assert ds.report.ok
    assert len(ds.names) == 2


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=st.text(alphabet="0123456789.-e \nx", max_size=60))
def test_arbitrary_label_text_never_crashes(tmp_path: Path, text: str) -> None:
    root = tmp_path / "h"
    if not root.exists():
        write_dataset(root, n_train=1, n_val=1)
    (root / "labels" / "train" / "0.txt").write_text(text)
    try:
        ds = load_yolo_dataset(root / "data.yaml", "train")
    except InvalidInputError as exc:
        message = str(exc)
        ds = None
    if ds is None:
        assert "no usable images" in message
    else:
        s = ds.samples[0]
        assert np.all(s.boxes[:, 0] >= 0)
        assert np.all(s.boxes[:, 2] <= s.width)
