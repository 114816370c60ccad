"""``spotlight spot check`` against fake SDK clients (the loopback Spot test lives beside it)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("bosdyn.client")

from bosdyn.api import image_pb2

import spotlight.robot.spot as spot_module
from spotlight.cli import main
from spotlight.geometry import Transform

from .conftest import FakeCommandClient, FakeImageClient, FakeStateClient, robot_state
from .test_spot_images import T_HAND_SENSOR, color_response, depth_response


class _Images(FakeImageClient):
    def list_image_sources(self, **_):
        names = ["hand_color_image", "hand_depth_in_hand_color_frame", "frontleft_fisheye_image"]
        return [image_pb2.ImageSource(name=n) for n in names]


class _SdkRobot:
    def __init__(self, images) -> None:
        self.command = FakeCommandClient([[]])
        self.clients = {
            "robot-command": self.command,
            "image": _Images(images),
            "robot-state": FakeStateClient(robot_state(Transform.from_rt(np.eye(3), [0, 0, 0.5]))),
        }

    def ensure_client(self, name: str):
        return self.clients[name]


@pytest.fixture
def fake_robot(monkeypatch: pytest.MonkeyPatch):
    rgb = np.full((48, 64, 3), 90, np.uint8)
    depth = np.full((48, 64), 1200, np.uint16)
    robot = _SdkRobot([color_response(rgb), depth_response(depth)])
    calls = []

    def connect(hostname, **kwargs):
        calls.append((hostname, kwargs))
        return robot

    monkeypatch.setattr(spot_module, "connect_spot", connect)
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "secret")
    return robot, calls


def test_check_writes_one_hand_frame_and_moves_nothing(fake_robot, tmp_path, capsys) -> None:
    robot, calls = fake_robot
    out = tmp_path / "check"
    code = main(
        [
            "spot",
            "check",
            "--hostname",
            "10.0.0.3",
            "--port",
            "4443",
            "--out",
            str(out),
            "--no-detect",
        ]
    )
    assert code == 0
    assert calls == [
        ("10.0.0.3", {"username": "user", "password": "secret", "port": 4443, "cert": None})
    ]
    text = capsys.readouterr().out
    assert "hand_color_image" in text and "moved nothing" in text
    record = json.loads((out / "hand_frame.json").read_text())
    assert record["world_frame"] == "vision"
    assert record["intrinsics"]["width"] == 64
    np.testing.assert_allclose(record["T_hand_camera"], T_HAND_SENSOR.matrix, atol=1e-9)
    assert np.asarray(record["T_world_camera"]).shape == (4, 4)
    assert (out / "hand_rgb.png").is_file() and (out / "hand_depth_mm.png").is_file()
    assert robot.command.sent == []  # no command reached the robot


def test_check_needs_credentials_and_the_hand_sources(
    fake_robot, tmp_path, monkeypatch, capsys
) -> None:
    monkeypatch.delenv("BOSDYN_CLIENT_PASSWORD")
    assert main(["spot", "check", "--hostname", "h", "--out", str(tmp_path)]) == 2
    assert "BOSDYN_CLIENT_PASSWORD" in capsys.readouterr().err
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "secret")
    robot, _ = fake_robot
    robot.clients["image"].list_image_sources = lambda **_: [
        image_pb2.ImageSource(name="back_fisheye_image")
    ]
    assert main(["spot", "check", "--hostname", "h", "--out", str(tmp_path), "--no-detect"]) == 2
    assert "hand_color_image" in capsys.readouterr().err


def test_check_runs_detection_and_reports_an_empty_view(fake_robot, tmp_path, capsys) -> None:
    out = tmp_path / "check"
    assert main(["spot", "check", "--hostname", "h", "--out", str(out)]) == 0
    assert json.loads((out / "switches.json").read_text()) == []  # a flat grey frame
    assert "no switch in view" in capsys.readouterr().out
