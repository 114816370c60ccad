from __future__ import annotations

import numpy as np
import pytest
import yaml

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.sim._views import random_camera_pose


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


def test_shelf_scenes_mount_switches_and_distractors_on_panels() -> None:
    rng = np.random.default_rng(3)
    worlds = [sim.random_wall_world(rng, shelf_fraction=1.0) for _ in range(6)]
    for w in worlds:
        panels = [b for b in w.boxes if b.name.startswith("shelf_panel")]
        assert panels, "a shelf scene has panels"
        fronts = {round(b.center[0] + b.size[0] / 2, 6) for b in panels}
        assert len(fronts) == 1  # all panels of one shelf share a front plane
        front = fronts.pop()
        for e in w.switches:
            # the casing sits on a panel: in front of the panels' plane and within one panel
            assert 0.0 < e.center[0] - front < 0.02
            assert any(
                abs(e.center[1] - b.center[1]) < b.size[1] / 2
                and abs(e.center[2] - b.center[2]) < b.size[2] / 2
                for b in panels
            )
    assert sum(len(w.decor) for w in worlds) > 0


def test_shelf_fraction_zero_keeps_the_walls_only_worlds() -> None:
    a = sim.random_wall_world(np.random.default_rng(5))
    b = sim.random_wall_world(np.random.default_rng(5), shelf_fraction=0.0)
    assert a == b
    assert not any(x.name.startswith("shelf") for x in a.boxes)


def test_shelf_fraction_out_of_range_is_an_input_error(tmp_path) -> None:
    with pytest.raises(InvalidInputError, match="shelf_fraction"):
        sim.random_wall_world(np.random.default_rng(0), shelf_fraction=1.5)
    with pytest.raises(InvalidInputError, match="shelf_fraction"):
        sim.write_yolo_dataset(tmp_path / "x", 2, shelf_fraction=-0.1, progress=False)


def test_n_distractors_sets_the_number_of_look_alikes() -> None:
    rng = np.random.default_rng(2)
    none = [sim.random_wall_world(rng, n_distractors=(0, 0)) for _ in range(5)]
    many = [sim.random_wall_world(rng, n_distractors=(6, 8)) for _ in range(5)]
    assert all(not w.decor for w in none)
    assert all(len(w.decor) <= 8 for w in many)
    assert np.mean([len(w.decor) for w in many]) >= 5  # a few may find no free spot


@pytest.mark.parametrize("bad", [(3, 1), (-1, 2), (1,), (0.5, 2), "2"])
def test_bad_count_ranges_are_input_errors(tmp_path, bad) -> None:
    with pytest.raises(InvalidInputError, match="n_distractors"):
        sim.random_wall_world(np.random.default_rng(0), n_distractors=bad)
    with pytest.raises(InvalidInputError, match="n_switches"):
        sim.random_wall_world(np.random.default_rng(0), n_switches=bad)
    with pytest.raises(InvalidInputError, match="n_distractors"):
        sim.write_yolo_dataset(tmp_path / "x", 2, n_distractors=bad, progress=False)


def test_random_camera_pose_min_height_lifts_the_camera_above_the_floor() -> None:
    lows = []
    for seed in range(40):
        T = random_camera_pose(
            (0.0, 0.0, 0.3), (1.0, 0.0, 0.0), np.random.default_rng(seed), min_height=0.25
        )
        lows.append(T.matrix[2, 3])
        free = random_camera_pose((0.0, 0.0, 0.3), (1.0, 0.0, 0.0), np.random.default_rng(seed))
        if free.matrix[2, 3] >= 0.25:  # draws above the limit are unchanged
            np.testing.assert_allclose(T.matrix, free.matrix)
    assert min(lows) >= 0.25 - 1e-12
    assert any(abs(z - 0.25) < 1e-9 for z in lows)  # some draws were lifted


def test_random_camera_pose_rejects_a_non_finite_min_height() -> None:
    with pytest.raises(InvalidInputError, match="min_height"):
        random_camera_pose(
            (0.0, 0.0, 0.3), (1.0, 0.0, 0.0), np.random.default_rng(0), min_height=float("nan")
        )
