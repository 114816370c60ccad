from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from spotlight.detect import OnnxDetector, YoloDetector
from spotlight.detect._preprocess import letterbox, to_input_tensor
from spotlight.errors import CheckpointError, CheckpointFailure, InvalidInputError

from .conftest import match_one_to_one, read_rgb

pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")


@pytest.fixture(scope="module")
def onnx_path(detector: YoloDetector, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return detector.export_onnx(tmp_path_factory.mktemp("onnx") / "yolov8n.onnx", dynamic=True)


def test_onnx_raw_matches_fixture(onnx_path: Path, ultralytics_fixtures: Path) -> None:
    ort_det = OnnxDetector(onnx_path, threads=2)
    assert ort_det.names == ["light_switch"]
    x = torch.from_numpy(np.load(ultralytics_fixtures / "input_640.npy"))
    ref = np.load(ultralytics_fixtures / "raw_640.npy")
    assert np.abs(ort_det.forward_raw(x).numpy() - ref).max() < 1e-3


def _arr(ds: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[type-arg]
    return (
        np.array([d.bbox.xyxy() for d in ds]).reshape(-1, 4),
        np.array([d.score for d in ds]),
        np.array([d.class_id for d in ds]),
    )


def test_onnx_detect_same_boxes(
    onnx_path: Path,
    detector: YoloDetector,
    letterbox_cases: list[dict],  # type: ignore[type-arg]
    ultralytics_fixtures: Path,
) -> None:
    ort_det = OnnxDetector(onnx_path, threads=2)
    for c in letterbox_cases:  # dynamic H, W: the rect letterbox works
        rgb = read_rgb(ultralytics_fixtures / c["image"])
        # moderate threshold: identical to the torch backend
        a = detector.detect(rgb, conf=0.01, max_det=50)
        b = ort_det.detect(rgb, conf=0.01, max_det=50)
        assert len(a) == len(b) > 40
        assert match_one_to_one(*_arr(a), *_arr(b)) == len(a)
        # conf=0.001 keeps 300 of ~6000 near-tied boxes; float-level differences may swap a few at
        # the max_det cut, so hold it to compare_raw.py's standard (>= 97% matched) vs ultralytics
        got = ort_det.detect(rgb, conf=0.001)
        ref = c["results"]
        n = match_one_to_one(
            *_arr(got), np.array(ref["xyxy"]), np.array(ref["conf"]), np.array(ref["cls"])
        )
        assert len(got) == 300
        assert n >= 291
    assert ort_det.detect_batch([]) == []


@pytest.mark.slow
def test_onnx_static_shape(
    detector: YoloDetector, tmp_path: Path, ultralytics_fixtures: Path
) -> None:
    path = detector.export_onnx(tmp_path / "static.onnx", imgsz=320, dynamic=False)
    ort_det = OnnxDetector(path)
    rgb = read_rgb(ultralytics_fixtures / "image_500x333.png")
    got = ort_det.detect(rgb, conf=0.005, max_det=10)
    ref = detector.detect(rgb, conf=0.005, max_det=10, imgsz=320, rect=False)
    assert len(got) == len(ref) > 0
    assert [d.score for d in got] == pytest.approx([d.score for d in ref], abs=1e-5)
    lb, _ = letterbox(rgb, 640)
    with pytest.raises(InvalidInputError) as err:
        ort_det.forward_raw(to_input_tensor([lb]))
    assert err.value.argument == "x"


def test_onnx_bad_files(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError) as err:
        OnnxDetector(tmp_path / "missing.onnx")
    assert err.value.failure is CheckpointFailure.NOT_FOUND
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(CheckpointError) as err:
        OnnxDetector(bad)
    assert err.value.failure is CheckpointFailure.FORMAT


def test_onnx_ultralytics_style_metadata(onnx_path: Path, tmp_path: Path) -> None:
    import onnx

    proto = onnx.load(str(onnx_path))
    del proto.metadata_props[:]
    for k, v in {"stride": "32", "names": "{0: 'light_switch'}"}.items():
        e = proto.metadata_props.add()
        e.key, e.value = k, v
    path = tmp_path / "ultra.onnx"
    onnx.save(proto, str(path))
    det = OnnxDetector(path)
    assert det.names == ["light_switch"]
    assert det.stride == 32


def test_onnx_graph_is_written_for_onnxruntime(
    onnx_path: Path, detector: YoloDetector, ultralytics_fixtures: Path
) -> None:
    import onnx

    ops = [n.op_type for n in onnx.load(str(onnx_path)).graph.node]
    # C2f halves as two convolutions (no Split forcing NCHWc -> NCHW reorders); DFL without an
    # axis-1 Softmax (slow in onnxruntime) and without its 1x1 convolution
    assert "Split" not in ops and "Softmax" not in ops
    assert ops.count("Conv") == 64 + 8 - 1
    rgb = read_rgb(ultralytics_fixtures / "image_480x640.png")
    lb, _ = letterbox(rgb, 640)
    x = to_input_tensor([lb])
    ort_det = OnnxDetector(onnx_path, threads=1)
    assert torch.equal(ort_det._prepare([lb]), x.contiguous())
    got = ort_det.forward_raw(x).numpy()
    assert np.abs(got - detector.forward_raw(x).numpy()).max() < 1e-3
