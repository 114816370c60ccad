from __future__ import annotations

import numpy as np
import pytest
import yaml

from spotlight import sim
from spotlight.errors import InvalidInputError


def test_write_yolo_dataset_layout_and_labels(tmp_path) -> None:
    data = sim.write_yolo_dataset(
        tmp_path / "ds", 10, seed=1, imgsz=160, views_per_scene=5, progress=False
    )
    cfg = yaml.safe_load(data.read_text())
    assert cfg["names"] == {0: "switch"}
    assert cfg["nc"] == 1
    images = sorted((tmp_path / "ds" / "images").rglob("*.jpg"))
    labels = sorted((tmp_path / "ds" / "labels").rglob("*.txt"))
    assert len(images) == 10
    assert len(labels) == 10
    n_boxes = 0
    for lab in labels:
        for line in lab.read_text().splitlines():
            cls, *vals = line.split()
            assert cls == "0"
            v = np.array([float(x) for x in vals])
            assert v.shape == (4,)
            assert np.all((v >= 0) & (v <= 1))
            n_boxes += 1
    assert n_boxes > 0
    splits = {p.parent.name for p in images}
    assert splits <= {"train", "val", "test"}


def test_write_yolo_dataset_is_deterministic(tmp_path) -> None:
    a = sim.write_yolo_dataset(tmp_path / "a", 3, seed=4, imgsz=96, progress=False).parent
    b = sim.write_yolo_dataset(tmp_path / "b", 3, seed=4, imgsz=96, progress=False).parent
    la = sorted(p.read_text() for p in (a / "labels").rglob("*.txt"))
    lb = sorted(p.read_text() for p in (b / "labels").rglob("*.txt"))
    assert la == lb


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"n_images": 0}, "n_images"),
        ({"n_images": 2, "imgsz": 8}, "imgsz"),
        ({"n_images": 2, "split": (0.5, 0.5, 0.5)}, "split"),
    ],
    ids=["zero-images", "tiny-imgsz", "bad-split"],
)
def test_write_yolo_dataset_bad_input(tmp_path, kwargs, arg) -> None:
    with pytest.raises(InvalidInputError, match=arg):
        sim.write_yolo_dataset(tmp_path / "x", progress=False, **kwargs)


def test_random_wall_world_has_switches_and_distractors() -> None:
    rng = np.random.default_rng(0)
    worlds = [sim.random_wall_world(rng) for _ in range(10)]
    assert all(1 <= len(w.switches) <= 4 for w in worlds)
    assert sum(len(w.decor) for w in worlds) > 0
