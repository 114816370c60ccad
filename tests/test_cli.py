"""The ``spotlight`` command: help, user errors as exit code 2, and the image commands."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from spotlight import sim
from spotlight.cli import main
from spotlight.sim._render import ElementTruth


def test_help_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "demo" in capsys.readouterr().out
    for command in ("demo", "eval", "detect", "refine", "train", "val", "export"):
        with pytest.raises(SystemExit) as info:
            main([command, "--help"])
        assert info.value.code == 0
    with pytest.raises(SystemExit):
        main(["--version"])
    assert "spotlight" in capsys.readouterr().out


def _rendered_png(tmp_path: Path) -> tuple[Path, ElementTruth]:
    world = sim.make_world("test_rig", seed=0)
    T = sim.look_at_element(world, world.elements[0].element_id, distance=0.5)
    out = sim.render(world, T, sim.default_intrinsics(640, 480), rng=np.random.default_rng(0))
    path = tmp_path / "rig.png"
    cv2.imwrite(str(path), cv2.cvtColor(out.frame.rgb, cv2.COLOR_RGB2BGR))
    truth = next(t for t in out.truth if t.element_id == world.elements[0].element_id)
    return path, truth


def test_detect_writes_json_and_drawings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    image, _ = _rendered_png(tmp_path)
    assert main(["detect", str(image), "--out", str(tmp_path / "out"), "--imgsz", "320"]) == 0
    records = json.loads((tmp_path / "out" / "detections.json").read_text())
    assert list(records) == [str(image)]
    assert (tmp_path / "out" / "rig_det.png").is_file()
    assert "detections" in capsys.readouterr().out


def test_refine_prints_a_box(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image, truth = _rendered_png(tmp_path)
    b = truth.bbox.expand(1.1)
    assert main(["refine", str(image), "--box", str(b.x1), str(b.y1), str(b.x2), str(b.y2)]) == 0
    refined = json.loads(capsys.readouterr().out)["refined"]
    assert len(refined) == 4
    assert refined[0] < refined[2]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["detect", "no_such_image.png", "--out", "{tmp}"], "cannot read image"),
        (["refine", "no_such_image.png", "--box", "0", "0", "10", "10"], "cannot read image"),
        (["eval", "XX", "--trials", "1"], "unknown experiment"),
        (["eval", "CF", "--trials", "1", "--box-noise", "-0.1"], "box_noise"),
        (["val", "{tmp}/missing.yaml"], "missing.yaml"),
        (["detect", "x.png", "--weights", "{tmp}/nope.pt", "--out", "{tmp}"], "nope.pt"),
        (["train", "{tmp}/data.yaml", "--epochs", "0"], "--epochs"),
        (["train", "{tmp}/data.yaml", "--imgsz", "100"], "--imgsz"),
        (["train", "{tmp}/missing.yaml", "--out", "{tmp}/run"], "missing.yaml"),
    ],
    ids=[
        "detect-missing-image",
        "refine-missing-image",
        "unknown-experiment",
        "negative-box-noise",
        "missing-data",
        "missing-weights",
        "train-zero-epochs",
        "train-imgsz-not-a-stride-multiple",
        "train-missing-data",
    ],
)
def test_user_errors_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv, message
) -> None:
    code = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert message in err
    assert len(err.splitlines()) == 1
