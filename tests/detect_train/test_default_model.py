"""The packaged default detector: present, small, loadable, and finds a rendered switch."""

from __future__ import annotations

import importlib.resources
import json

import numpy as np
import pytest

from spotlight.detect import YoloDetector

WEIGHTS = importlib.resources.files("spotlight.detect").joinpath("weights")


def _present() -> bool:
    return WEIGHTS.joinpath("default.safetensors").is_file()


pytestmark = pytest.mark.skipif(not _present(), reason="default weights not packaged")


def test_default_weights_are_small_and_documented() -> None:
    f = WEIGHTS.joinpath("default.safetensors")
    with importlib.resources.as_file(f) as p:
        assert p.stat().st_size <= 8 * 1024 * 1024
    meta = json.loads(WEIGHTS.joinpath("default.json").read_text())
    assert meta["names"] == ["switch"]
    assert "synthetic_test" in meta["evaluation"]
    assert "real_heldout_test" in meta["evaluation"]


def test_default_detector_loads_and_detects() -> None:
    det = YoloDetector.default()
    assert det.names == ["switch"]
    out = det.detect(np.full((240, 320, 3), 128, np.uint8), conf=0.25, imgsz=320)
    assert isinstance(out, list)


@pytest.mark.slow
def test_default_detector_finds_switches_in_sim_renders(tmp_path) -> None:  # type: ignore[no-untyped-def]
    sim = pytest.importorskip("spotlight.sim")
    from spotlight.detect.train import load_yolo_dataset

    y = sim.write_yolo_dataset(tmp_path / "d", 8, seed=12345, imgsz=320, progress=False)
    ds = load_yolo_dataset(y, "train")
    det = YoloDetector.default()
    hits = total = 0
    from spotlight.detect.train._data import read_rgb

    for s in ds.samples:
        dets = det.detect(read_rgb(s.image), conf=0.25, imgsz=320)
        for _, b in s.bboxes():
            total += 1
            hits += any(d.bbox.iou(b) >= 0.5 for d in dets)
    assert total > 0
    assert hits / total >= 0.5
