"""Package-level guards: light import, sorted __all__, errors, the Robot protocol (imports: test_imports.py)."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import spotlight
from spotlight import errors
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose

SRC = Path(spotlight.__file__).resolve().parent
API_SURFACE = Path(__file__).parent / "data" / "api_surface.json"


def test_import_is_light() -> None:
    code = "import sys, spotlight; bad = [m for m in ('torch', 'open3d', 'cv2', 'matplotlib', 'httpx') if m in sys.modules]; print(bad)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
    assert out.stderr == ""


@pytest.mark.parametrize("module", ["spotlight.pipeline", "spotlight.explore", "spotlight.detect"])
def test_pipeline_and_configs_import_without_torch(module: str) -> None:
    """Configs and the composition load without torch; the detector brings it on first use."""
    code = f"import sys, {module}; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stdout + out.stderr


def test_version_is_exposed() -> None:
    out = subprocess.run(
        [sys.executable, "-c", "import spotlight; print(spotlight.__version__)"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == spotlight.__version__
    assert spotlight.__version__.count(".") >= 2


def _isort_key(name: str) -> tuple[int, str]:
    """ruff RUF022's "isort-style" order: SCREAMING_CASE, then CamelCase, then the rest."""
    if name.isupper() or (name.replace("_", "").isupper() and "_" in name):
        return (0, name)
    return (1, name) if name[:1].isupper() else (2, name)


def _public_modules() -> list[str]:
    names = ["spotlight"]
    for info in pkgutil.walk_packages([str(SRC)], prefix="spotlight."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        if info.name.startswith("spotlight.robot.spot"):
            continue  # needs the `spot` extra; covered in tests/robot
        names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _public_modules())
def test_all_is_sorted_and_resolves(name: str) -> None:
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    assert exported is not None, f"{name} has no __all__"
    assert list(exported) == sorted(exported, key=_isort_key), (
        f"{name}.__all__ is not sorted (ruff RUF022)"
    )
    missing = [n for n in exported if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names missing attributes: {missing}"


def test_api_surface_matches_checked_in_list() -> None:
    """The public names are a contract: changing them means regenerating tests/data/api_surface.json."""
    surface = {
        name: sorted(getattr(importlib.import_module(name), "__all__", []))
        for name in _public_modules()
    }
    expected = json.loads(API_SURFACE.read_text())
    assert surface == expected, (
        "public API changed: run `python tests/regenerate_api_surface.py` if intended"
    )


MAX_PUBLIC_NAMES = 150  # the library's own API (issue 21)
MAX_TESTING_NAMES = 40  # spotlight.testing: a test-support namespace with its own budget (issue 28)


def test_public_names_stay_within_budget() -> None:
    surface = json.loads(API_SURFACE.read_text())
    testing = sum(len(v) for k, v in surface.items() if k.startswith("spotlight.testing"))
    library = sum(len(v) for v in surface.values()) - testing
    assert library <= MAX_PUBLIC_NAMES, f"{library} public names (budget {MAX_PUBLIC_NAMES})"
    assert testing <= MAX_TESTING_NAMES, f"spotlight.testing has {testing} names"


def test_error_tree() -> None:
    assert issubclass(errors.InvalidInputError, ValueError)
    assert issubclass(errors.MissingDependencyError, ImportError)
    assert issubclass(errors.UnsafeCheckpointError, errors.CheckpointError)
    for sub in (errors.VLMTimeoutError, errors.VLMResponseError):
        assert issubclass(sub, errors.VLMError)
    # the enums of the errors' structured fields
    reasons = {errors.CheckpointFailure, errors.PoseFailure, errors.RobotFailure}
    for name in errors.__all__:
        obj = getattr(errors, name)
        assert obj in reasons or issubclass(obj, errors.SpotlightError), name
    pose = errors.PoseError("no depth", failure=errors.PoseFailure.NO_DEPTH)
    assert pose.failure is errors.PoseFailure.NO_DEPTH and str(pose) == "no depth"
    ckpt = errors.CheckpointError("gone", failure=errors.CheckpointFailure.NOT_FOUND)
    assert ckpt.failure is errors.CheckpointFailure.NOT_FOUND and str(ckpt) == "gone"
    unsafe = errors.UnsafeCheckpointError("refused", global_name="os.system")
    assert unsafe.failure is errors.CheckpointFailure.UNSAFE_GLOBAL
    robot = errors.RobotError("lease lost", failure=errors.RobotFailure.SDK)
    assert robot.failure is errors.RobotFailure.SDK and errors.RobotError("x").failure is None
    err = errors.VLMResponseError("bad", raw="text")
    assert err.raw == "text" and err.body == "text"
    inv = errors.InvalidInputError("x: bad", argument="x", expected="int", got=1.5)
    assert (inv.argument, inv.expected, inv.got) == ("x", "int", 1.5)


def test_require_names_the_extra() -> None:
    from spotlight._deps import require

    with pytest.raises(errors.MissingDependencyError) as err:
        require("not_a_real_module_xyz", extra="viz")
    assert (err.value.module, err.value.extra) == ("not_a_real_module_xyz", "viz")
    assert "spotlight[viz]" in str(err.value)  # the message says how to install it
    assert require("json", extra="core") is json


def test_outcome_and_se2() -> None:
    ok = InteractionOutcome(OutcomeStatus.SUCCESS)
    assert ok.ok and ok.reason == ""
    bad = InteractionOutcome("timeout")
    assert not bad.ok and bad.status is OutcomeStatus.TIMEOUT and bad.reason == "timeout"
    T = SE2Pose(1.0, 2.0, 1.5707963267948966).to_transform(z=0.5)
    assert T.apply([1.0, 0.0, 0.0]).round(9).tolist() == [1.0, 3.0, 0.5]
    with pytest.raises(errors.InvalidInputError) as bad:
        SE2Pose(0.0, 0.0, float("nan"))
    assert bad.value.argument == "yaw"


def test_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute"):
        _ = spotlight.not_a_name  # type: ignore[attr-defined]


def test_robot_protocol_is_structural() -> None:
    class Minimal:
        def capture(self, camera): ...
        def move_base(self, pose, *, timeout_s=30.0): ...
        def move_camera(self, T_world_camera, *, timeout_s=10.0): ...
        def execute(self, primitive, *, at, timeout_s=15.0): ...
        def stow(self): ...

    assert isinstance(Minimal(), Robot)
    assert not isinstance(object(), Robot)
