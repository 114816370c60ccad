from __future__ import annotations

import contextlib
import json
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.detect import YoloDetector, build_model, load_checkpoint
from spotlight.detect._checkpoint import read_torch_pickle
from spotlight.errors import CheckpointError, CheckpointFailure, UnsafeCheckpointError

from .conftest import rewrite_pickle


def _raw(det: YoloDetector, fixtures: Path) -> np.ndarray:
    x = torch.from_numpy(np.load(fixtures / "input_640.npy"))
    return det.forward_raw(x).numpy()


@pytest.mark.parametrize("which", ["unfused", "fused"])
def test_raw_output_matches_ultralytics(
    which: str, detector: YoloDetector, detector_unfused: YoloDetector, ultralytics_fixtures: Path
) -> None:
    det = detector if which == "fused" else detector_unfused
    ref = np.load(ultralytics_fixtures / "raw_640.npy")
    got = _raw(det, ultralytics_fixtures)
    assert got.shape == ref.shape == (1, 5, 8400)
    assert got.dtype == np.float32
    assert np.abs(got[:, :4] - ref[:, :4]).max() < 1e-3  # pixels
    assert np.abs(got[:, 4:] - ref[:, 4:]).max() < 1e-3  # scores (actually ~1e-7)
    assert np.abs(got[:, 4:] - ref[:, 4:]).max() < 1e-6


def test_checkpoint_metadata(detector: YoloDetector, fixture_pt: Path) -> None:
    ck = load_checkpoint(fixture_pt)
    assert ck.names == ["light_switch"] == detector.names
    assert ck.model.config.scale == "n"
    assert ck.model.nc == 1
    assert ck.model.stride.tolist() == [8.0, 16.0, 32.0]
    assert ck.source_format == "ultralytics"
    assert ck.extra["version"] == "8.4.190"
    assert ck.imgsz == 64
    # weights are fp16 in the file and float32 after loading
    assert all(p.dtype == torch.float32 for p in ck.model.parameters())


# -- malicious pickles --------------------------------------------------------------------------
class _Evil:
    def __init__(self, cmd: str) -> None:
        self.cmd = cmd

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (os.system, (self.cmd,))


def test_malicious_torch_save_is_refused_and_runs_nothing(tmp_path: Path) -> None:
    sentinel = tmp_path / "pwned"
    evil = tmp_path / "evil.pt"
    torch.save({"model": _Evil(f"touch {sentinel}"), "names": {0: "x"}}, evil)
    with pytest.raises(UnsafeCheckpointError) as err:
        YoloDetector.from_checkpoint(evil)
    assert err.value.global_name is not None
    assert err.value.global_name.endswith("system")  # posix.system / os.system
    assert err.value.global_name in str(err.value)
    assert not sentinel.exists()


@pytest.mark.parametrize(
    "payload",
    [
        (eval, ("__import__('os').system('touch {s}')",)),
        (getattr, ("text", "upper")),
        (__import__, ("os",)),
    ],
    ids=["eval", "getattr", "import"],
)
def test_other_dangerous_globals_refused(tmp_path: Path, payload: tuple) -> None:
    sentinel = tmp_path / "pwned"
    fn, args = payload
    args = tuple(a.format(s=sentinel) if isinstance(a, str) else a for a in args)

    class R:
        def __reduce__(self):  # type: ignore[no-untyped-def]
            return (fn, args)

    path = tmp_path / "evil.pt"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("archive/data.pkl", pickle.dumps({"model": R()}, protocol=2))
    with pytest.raises(UnsafeCheckpointError):
        read_torch_pickle(path)
    assert not sentinel.exists()


def test_malicious_global_inside_real_checkpoint(tmp_path: Path, fixture_pt: Path) -> None:
    # A real ultralytics checkpoint whose pickle was edited to reference os.system as a "module".
    bad = rewrite_pickle(
        fixture_pt,
        tmp_path / "bad.pt",
        {b"cultralytics.nn.modules.block\nSPPF\n": b"cos\nsystem\n"},
    )
    with pytest.raises(UnsafeCheckpointError) as err:
        load_checkpoint(bad)
    assert err.value.global_name == "os.system"
    assert err.value.failure is CheckpointFailure.UNSAFE_GLOBAL


# -- wrong task / corrupt ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("model_cls", "head", "task"),
    [
        ("SegmentationModel", "Segment", "segment"),
        ("PoseModel", "Pose", "pose"),
        ("ClassificationModel", "Classify", "classify"),
        ("OBBModel", "OBB", "obb"),
    ],
    ids=["segment", "pose", "classify", "obb"],
)
def test_non_detection_task_names_the_task(
    tmp_path: Path, fixture_pt: Path, model_cls: str, head: str, task: str
) -> None:
    path = rewrite_pickle(
        fixture_pt,
        tmp_path / f"{task}.pt",
        {
            b"\nDetectionModel\n": f"\n{model_cls}\n".encode(),
            b"ultralytics.nn.modules.head\nDetect\n": f"ultralytics.nn.modules.head\n{head}\n".encode(),
        },
    )
    with pytest.raises(CheckpointError) as err:
        YoloDetector.from_checkpoint(path)
    assert err.value.failure is CheckpointFailure.WRONG_TASK


def test_train_args_task_is_checked(tmp_path: Path, fixture_pt: Path) -> None:
    # only the train_args say "segment"
    path = rewrite_pickle(
        fixture_pt,
        tmp_path / "seg_args.pt",
        {b"X\x06\x00\x00\x00detect": b"X\x07\x00\x00\x00segment"},
    )
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    assert err.value.failure is CheckpointFailure.WRONG_TASK


def _truncated(src: Path, dst: Path) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) // 2])
    return dst


@pytest.mark.parametrize(
    ("make", "failure"),
    [
        (
            lambda src, d: ((d / "empty.pt").write_bytes(b"") and d / "empty.pt") or d / "empty.pt",
            CheckpointFailure.FORMAT,
        ),
        (
            lambda src, d: (d / "noise.pt").write_bytes(os.urandom(4096)) and d / "noise.pt",
            CheckpointFailure.FORMAT,
        ),
        (lambda src, d: _truncated(src, d / "half.pt"), CheckpointFailure.FORMAT),
        (
            lambda src, d: (
                (d / "plain.pkl").write_bytes(pickle.dumps({"a": 1})) and d / "plain.pkl"
            ),
            CheckpointFailure.FORMAT,
        ),
        (
            lambda src, d: (
                (d / "x.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{garbage")
                and d / "x.safetensors"
            ),
            CheckpointFailure.FORMAT,
        ),
        (lambda src, d: d / "missing.pt", CheckpointFailure.NOT_FOUND),
    ],
    ids=["empty", "noise", "truncated-zip", "bare-pickle", "bad-safetensors", "missing"],
)
def test_corrupt_files_raise_checkpoint_error(
    tmp_path: Path,
    fixture_pt: Path,
    make,  # type: ignore[no-untyped-def]
    failure: CheckpointFailure,
) -> None:
    path = make(fixture_pt, tmp_path)
    with pytest.raises(CheckpointError) as err:
        YoloDetector.from_checkpoint(path)
    assert err.value.failure is failure


def test_zip_without_model_is_checkpoint_error(tmp_path: Path) -> None:
    path = tmp_path / "other.pt"
    torch.save({"model": {"not": "a tensor"}, "x": 1}, path)
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    assert err.value.failure is CheckpointFailure.FORMAT


def test_missing_storage_record(tmp_path: Path, fixture_pt: Path) -> None:
    dst = tmp_path / "nostorage.pt"
    with zipfile.ZipFile(fixture_pt) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename != "last/data/0":
                zout.writestr(info.filename, zin.read(info.filename))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(dst)
    assert err.value.failure is CheckpointFailure.CORRUPT


# -- plain state_dict .pt ----------------------------------------------------------------------
def test_plain_state_dict_pt_roundtrip(tmp_path: Path) -> None:
    torch.manual_seed(0)
    m = build_model("n", nc=2).eval()
    path = tmp_path / "sd.pt"
    torch.save(m.state_dict(), path)
    ck = load_checkpoint(path)
    assert ck.model.config.scale == "n"
    assert ck.model.nc == 2
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        assert torch.allclose(ck.model(x), m(x), atol=1e-5)


# -- safetensors -------------------------------------------------------------------------------
def test_safetensors_roundtrip(
    tmp_path: Path, detector_unfused: YoloDetector, ultralytics_fixtures: Path
) -> None:
    path = detector_unfused.save(tmp_path / "w.safetensors")
    assert path.is_file()
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["names"] == ["light_switch"]
    assert side["model"]["scale"] == "n"
    assert side["fused"] is False
    det2 = YoloDetector.from_checkpoint(path, fuse=False, channels_last=False)
    assert det2.names == ["light_switch"]
    np.testing.assert_array_equal(
        _raw(det2, ultralytics_fixtures), _raw(detector_unfused, ultralytics_fixtures)
    )


def test_safetensors_fused_and_half(
    tmp_path: Path, detector: YoloDetector, ultralytics_fixtures: Path
) -> None:
    path = detector.save(tmp_path / "fused", half=True)
    assert path.name == "fused.safetensors"
    det2 = YoloDetector.from_checkpoint(path)
    assert det2.model.fused
    ref = np.load(ultralytics_fixtures / "raw_640.npy")
    assert np.abs(_raw(det2, ultralytics_fixtures)[:, :4] - ref[:, :4]).max() < 0.5  # fp16 weights


def test_safetensors_custom_scale_roundtrip(tmp_path: Path) -> None:
    det = YoloDetector.from_config(
        scale="n", nc=3, names=["a", "b", "c"], width=0.125, depth=0.2, seed=1
    )
    path = det.save(tmp_path / "tiny.safetensors")
    det2 = YoloDetector.from_checkpoint(path, fuse=False, channels_last=False)
    assert det2.names == ["a", "b", "c"]
    assert det2.model.config == det.model.config
    x = torch.rand(1, 3, 64, 64)
    assert torch.equal(det.forward_raw(x), det2.forward_raw(x))


def _edit_meta(path: Path, **changes: object) -> None:
    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    with safe_open(str(path), framework="pt") as f:
        meta = json.loads(f.metadata()["spotlight"])
    meta.update(changes)
    save_file(load_file(str(path)), str(path), metadata={"spotlight": json.dumps(meta)})


@pytest.mark.parametrize(
    ("changes", "failure"),
    [
        ({"task": "segment"}, CheckpointFailure.WRONG_TASK),
        ({"format": "something-else"}, CheckpointFailure.METADATA),
        ({"format_version": 99}, CheckpointFailure.METADATA),
        ({"names": ["a", "b"]}, CheckpointFailure.MISMATCH),
        (
            {
                "model": {"nc": 2, "depth": 0.33, "width": 0.25, "max_channels": 1024},
                "names": ["a", "b"],
            },
            CheckpointFailure.MISMATCH,
        ),
        (
            {"model": {"nc": 1, "depth": 0.33, "width": 0.5, "max_channels": 1024}},
            CheckpointFailure.MISMATCH,
        ),
    ],
    ids=["task", "format", "version", "names", "nc", "width"],
)
def test_safetensors_bad_metadata(
    tmp_path: Path, changes: dict, failure: CheckpointFailure
) -> None:
    det = YoloDetector.from_config(scale="n", nc=1, seed=0)
    path = det.save(tmp_path / "m.safetensors", half=True)
    _edit_meta(path, **changes)
    with pytest.raises(CheckpointError) as err:
        YoloDetector.from_checkpoint(path)
    assert err.value.failure is failure


def test_safetensors_sidecar_metadata_is_used(tmp_path: Path) -> None:
    from safetensors.torch import load_file, save_file

    det = YoloDetector.from_config(scale="n", nc=1, names=["sw"], seed=0)
    path = det.save(tmp_path / "m.safetensors", half=True)
    save_file(load_file(str(path)), str(path))  # header metadata stripped
    assert YoloDetector.from_checkpoint(path).names == ["sw"]
    path.with_suffix(".json").unlink()
    with pytest.raises(CheckpointError) as err:
        YoloDetector.from_checkpoint(path)
    assert err.value.failure is CheckpointFailure.METADATA


def test_default_weights() -> None:
    import importlib.resources

    res = importlib.resources.files("spotlight.detect").joinpath("weights", "default.safetensors")
    if res.is_file():
        det = YoloDetector.default()
        assert det.nc >= 1
        assert det.names
    else:
        with pytest.raises(CheckpointError) as err:
            YoloDetector.default()
        assert err.value.failure is CheckpointFailure.NOT_FOUND


@pytest.fixture(scope="module")
def fixture_records(fixture_pt: Path) -> tuple[bytes, dict[str, bytes]]:
    with zipfile.ZipFile(fixture_pt) as zf:
        pkl = zf.read("last/data.pkl")
        records = {
            n.rsplit("/", 1)[1]: zf.read(n) for n in zf.namelist() if n.startswith("last/data/")
        }
    return pkl, records


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_fuzzed_pickles_only_raise_checkpoint_errors(
    data: st.DataObject, fixture_records: tuple[bytes, dict[str, bytes]]
) -> None:
    from spotlight.detect._checkpoint import checkpoint_from_object, unpickle_bytes

    pkl = bytearray(fixture_records[0])
    records = fixture_records[1]
    for _ in range(data.draw(st.integers(1, 8))):
        pkl[data.draw(st.integers(0, len(pkl) - 1))] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()):
        pkl = pkl[: data.draw(st.integers(0, len(pkl)))]

    def read_record(key: str) -> bytes:
        if key not in records:
            raise CheckpointError(f"no record {key}")
        return records[key]

    with contextlib.suppress(CheckpointError):  # includes UnsafeCheckpointError
        obj = unpickle_bytes(bytes(pkl), read_record)
        checkpoint_from_object(obj, where="fuzz")
