"""``spotlight spot check`` against the loopback Spot: the first minutes on a robot, over real gRPC."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip(
    "bosdyn.client", reason="the loopback Spot needs the spot extra (bosdyn-client)"
)
if shutil.which("openssl") is None:  # pragma: no cover
    pytest.skip("the loopback Spot needs the openssl command", allow_module_level=True)

from spotlight import sim
from spotlight.cli import main


def test_spot_check_authenticates_captures_and_moves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    world = sim.make_world("test_rig")
    with sim.SpotLoopback(world, seed=1, time_scale=50.0) as loop:
        monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", loop.username)
        monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", loop.password)
        out = tmp_path / "check"
        argv = ["spot", "check", "--hostname", "127.0.0.1", "--port", str(loop.port)]
        rc = main([*argv, "--cert", str(loop.ca_cert), "--out", str(out), "--no-detect"])
        commands = list(loop.contacts)
    assert rc == 0
    text = capsys.readouterr().out
    assert "time sync established" in text and "hand_color_image" in text
    assert "moved nothing" in text
    meta = json.loads((out / "hand_frame.json").read_text())
    assert meta["intrinsics"]["width"] == 640 and len(meta["T_world_camera"]) == 4
    assert (out / "hand_rgb.png").stat().st_size > 0 and (out / "hand_depth_mm.png").exists()
    assert commands == []  # no press, turn or drag reached the world


def test_spot_check_with_a_wrong_password_is_a_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with sim.SpotLoopback(sim.make_world("test_rig"), seed=1) as loop:
        monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", loop.username)
        monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "not-the-password")
        argv = ["spot", "check", "--hostname", "127.0.0.1", "--port", str(loop.port)]
        rc = main([*argv, "--cert", str(loop.ca_cert), "--out", str(tmp_path)])
    assert rc != 0
    assert "connecting to 127.0.0.1" in capsys.readouterr().err
