from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
import torch

from spotlight.detect import YoloDetector, build_model
from spotlight.detect.train import TrainConfig, load_yolo_dataset, train
from spotlight.errors import InvalidInputError, TrainingError

from ._helpers import write_dataset

TINY = {"width": 0.0625, "depth": 0.1}
FAST = {"imgsz": 64, "batch": 4, "num_threads": 1, "close_mosaic": 1}


def _cfg(**kw: object) -> TrainConfig:
    return TrainConfig(**{**FAST, **kw})  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("ds"), n_train=6, n_val=2)


def _model(seed: int = 0) -> torch.nn.Module:
    torch.manual_seed(seed)
    return build_model("n", nc=1, **TINY)


def test_train_writes_loadable_checkpoints(tmp_path: Path, data: Path) -> None:
    r = train(data, _cfg(epochs=2), model=_model(), out_dir=tmp_path / "run", progress=False)
    assert r.epochs_done == 2
    assert len(r.history) == 2
    assert r.metrics is not None
    assert 0.0 <= r.metrics.map50 <= 1.0
    assert {"box", "cls", "dfl", "map50"} <= set(r.history[-1])
    for p in (r.last, r.best, tmp_path / "run" / "state.pt"):
        assert p.is_file()
    det = YoloDetector.from_checkpoint(r.last)
    assert det.names == ["switch"]
    img = np.zeros((72, 96, 3), np.uint8)
    assert isinstance(det.detect(img, conf=0.001, imgsz=64), list)


def test_resume_matches_uninterrupted_run(tmp_path: Path, data: Path) -> None:
    cfg = _cfg(epochs=2, seed=3)
    full = train(data, cfg, model=_model(), out_dir=tmp_path / "full", progress=False)
    cut = cfg.model_copy(update={"time_limit_s": 1e-3})
    train(data, cut, model=_model(), out_dir=tmp_path / "part", progress=False)
    part = train(data, cfg, model=_model(), out_dir=tmp_path / "part", resume=True, progress=False)
    assert part.epochs_done == 2
    a = YoloDetector.from_checkpoint(full.last, fuse=False).model.state_dict()
    b = YoloDetector.from_checkpoint(part.last, fuse=False).model.state_dict()
    for k in a:
        torch.testing.assert_close(a[k], b[k], atol=1e-5, rtol=1e-4, msg=k)


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path: Path, data: Path) -> None:
    out = tmp_path / "run"
    r = train(data, _cfg(epochs=1), model=_model(), out_dir=out, progress=False)
    digest = hashlib.sha256(r.last.read_bytes()).hexdigest()
    bad = _model()
    with torch.no_grad():
        next(bad.parameters()).fill_(float("nan"))
    with pytest.raises(TrainingError) as ei:
        train(data, _cfg(epochs=1), model=bad, out_dir=out, progress=False)
    assert (ei.value.epoch, ei.value.step) == (1, 1)
    assert ei.value.last_checkpoint == r.last
    assert hashlib.sha256(r.last.read_bytes()).hexdigest() == digest


def test_zero_usable_images_fails_before_training(tmp_path: Path) -> None:
    y = write_dataset(tmp_path / "ds", n_train=2, n_val=1)
    for p in (tmp_path / "ds" / "labels" / "train").glob("*.txt"):
        p.write_text("5 0.5 0.5 0.1 0.1\n")
    with pytest.raises(InvalidInputError, match="no usable images"):
        train(y, _cfg(epochs=1), model=_model(), out_dir=tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_yaml_pointing_nowhere(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match=str((tmp_path / "missing.yaml").resolve())):
        train(tmp_path / "missing.yaml", _cfg(epochs=1), out_dir=tmp_path / "run", progress=False)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"epochs": 0}, "epochs"),
        ({"imgsz": 65}, "imgsz"),
        ({"optimizer": "Adam"}, "optimizer"),
        ({"load_size": 16}, "load_size"),
        ({"val_imgsz": 100}, "val_imgsz"),
        ({"epoch": 3}, "epoch"),
        ({"zoom": 0.5}, "zoom"),
        ({"zoom_prob": 1.5}, "zoom_prob"),
    ],
    ids=["epochs", "imgsz", "optimizer", "load_size", "val_imgsz", "unknown", "zoom", "zoom_prob"],
)
def test_bad_settings_name_the_field(kw: dict[str, object], field: str) -> None:
    with pytest.raises(InvalidInputError) as ei:
        TrainConfig(**kw)  # type: ignore[arg-type]
    assert ei.value.argument == field


def test_train_rejects_a_config_that_is_not_a_train_config(tmp_path: Path, data: Path) -> None:
    with pytest.raises(InvalidInputError) as ei:
        train(data, {"epochs": 1}, out_dir=tmp_path / "run")  # type: ignore[arg-type]
    assert ei.value.argument == "config"
    assert not (tmp_path / "run").exists()


def test_train_rejects_a_model_of_the_wrong_kind(tmp_path: Path, data: Path) -> None:
    with pytest.raises(InvalidInputError) as ei:
        train(data, _cfg(epochs=1), model=3.5, out_dir=tmp_path / "run", progress=False)
    assert ei.value.argument == "model"


def test_finetune_from_checkpoint_with_new_class_count(tmp_path: Path, data: Path) -> None:
    r = train(data, _cfg(epochs=1), model=_model(), out_dir=tmp_path / "a", progress=False)
    two = {"path": str(data.parent), "train": "images/train", "names": ["a", "b"]}
    r2 = train(two, _cfg(epochs=1), model=r.last, out_dir=tmp_path / "b", progress=False)
    assert YoloDetector.from_checkpoint(r2.last).names == ["a", "b"]
    assert len(load_yolo_dataset(two)) == 6


def test_evaluate_runs_the_detector(tmp_path: Path, data: Path) -> None:
    import spotlight.detect as sd

    r = sd.train.train(
        data, _cfg(epochs=1), model=_model(), out_dir=tmp_path / "run", progress=False
    )
    det = YoloDetector.from_checkpoint(r.last)
    m = sd.evaluate(det, data, split="val", imgsz=64, progress=False)
    assert m.n_images == 2
    assert m.n_gt == load_yolo_dataset(data, "val").n_boxes
    assert 0.0 <= m.map50 <= 1.0
    with pytest.raises(InvalidInputError, match="detector"):
        sd.evaluate(object(), data)  # type: ignore[arg-type]


def test_crop_training_validates_and_records_the_inference_size(tmp_path: Path, data: Path) -> None:
    cfg = _cfg(epochs=1, load_size=96, val_imgsz=96)
    r = train(data, cfg, model=_model(), out_dir=tmp_path / "run", progress=False)
    assert r.metrics is not None
    assert YoloDetector.from_checkpoint(r.best).imgsz == 96
