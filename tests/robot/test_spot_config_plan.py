"""SpotConfig validation and the pure primitive plans (no bosdyn needed)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform
from spotlight.robot import HAND_CAMERA
from spotlight.robot.spot import (
    FORCE_CAP_N,
    SDK_DEFAULT_MAX_FORCE_N,
    WRIST_TFORM_JAW_TIP_M,
    PrimitiveKind,
    SpotConfig,
    StepKind,
    UnsupportedPrimitiveError,
    classify_primitive,
    plan_primitive,
    reach_violations,
    tool_pose_facing,
)
from spotlight.types import ElementPose, MotionPrimitive, MotionType

WALL = ElementPose(center=[1.0, 0.0, 1.0], normal=[-1.0, 0.0, 0.0])  # wall facing -x


# -- config -----------------------------------------------------------------------------------
def test_defaults_follow_the_authors() -> None:
    c = SpotConfig()
    assert c.stiffness == (200.0, 500.0, 500.0, 60.0, 60.0, 60.0)
    assert c.damping == (2.5, 2.5, 2.5, 1.0, 1.0, 1.0)
    assert c.push_force_n == 8.0
    assert (c.push_approach_m, c.push_depth_m, c.push_retreat_m) == (0.05, 0.04, 0.10)
    assert (c.turn_approach_m, c.turn_angle_deg, c.turn_retreat_m) == (0.045, 70.0, 0.15)
    assert c.cameras[HAND_CAMERA].color == "hand_color_image"
    assert c.cameras[HAND_CAMERA].depth == "hand_depth_in_hand_color_frame"
    assert c.world_frame == "vision"
    assert FORCE_CAP_N <= SDK_DEFAULT_MAX_FORCE_N / 2
    assert c.max_force_n <= FORCE_CAP_N


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"stiffness": (200, 500, -1, 60, 60, 60)}, "stiffness"),
        ({"damping": (2.5, 2.5, 2.5, 1, 1, -0.1)}, "damping"),
        ({"stiffness": (200, 500, float("nan"), 60, 60, 60)}, "stiffness"),
        ({"damping": (1, 2, 3)}, "damping"),
        ({"max_force_n": 60.0}, "max_force_n"),
        ({"max_force_n": 0.0}, "max_force_n"),
        ({"max_torque_nm": 15.0}, "max_torque_nm"),
        ({"push_force_n": 25.0}, "push_force_n"),  # above max_force_n (20)
        ({"push_force_n": -1.0}, "push_force_n"),
        ({"world_frame": "body"}, "world_frame"),
        ({"push_duration_s": 0.0}, "push_duration_s"),
        ({"feedback_period_s": -1.0}, "feedback_period_s"),
        ({"min_reach_m": 0.9}, "min_reach_m"),
        ({"cameras": {}}, "cameras"),
        ({"cameras": {HAND_CAMERA: {"color": "", "depth": "d"}}}, f"cameras.{HAND_CAMERA}"),
        ({"cameras": {"hand": {"color": "c", "depth": "d"}}}, "cameras"),  # no hand_camera
        ({"push_stiffness_n_per_m": 300.0}, "push_stiffness_n_per_m"),  # 12 N > 8 N at 4 cm
        ({"not_a_field": 1}, "not_a_field"),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_bad_values_raise_invalid_input_naming_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(InvalidInputError) as info:
        SpotConfig(**kwargs)
    assert info.value.argument == field.split(".")[0]
    assert field in str(info.value)


def test_config_is_frozen_and_loads_from_file(tmp_path) -> None:
    c = SpotConfig()
    with pytest.raises(InvalidInputError, match="frozen"):
        c.push_force_n = 1.0  # type: ignore[misc]
    p = tmp_path / "spot.json"
    p.write_text(json.dumps({"push_force_n": 5.0, "world_frame": "odom"}))
    loaded = SpotConfig.from_file(p)
    assert (loaded.push_force_n, loaded.world_frame) == (5.0, "odom")
    y = tmp_path / "spot.yaml"
    y.write_text("stiffness: [1, 2, 3, 4, 5, -6]\n")
    with pytest.raises(InvalidInputError) as err:
        SpotConfig.from_file(y)
    assert err.value.argument == "stiffness"
    with pytest.raises(InvalidInputError) as err:
        SpotConfig.from_file(tmp_path / "missing.json")
    assert err.value.argument == "path"


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6))
def test_stiffness_accepted_iff_non_negative_finite(values: list[float]) -> None:
    if all(math.isfinite(v) and v >= 0 for v in values):
        assert SpotConfig(stiffness=tuple(values)).stiffness == tuple(values)
    else:
        with pytest.raises(InvalidInputError) as info:
            SpotConfig(stiffness=tuple(values))
        assert info.value.argument == "stiffness"


# -- imports ----------------------------------------------------------------------------------
def test_importing_the_adapter_does_not_import_bosdyn() -> None:
    code = (
        "import sys, spotlight.robot, spotlight.robot.spot as s; s.SpotConfig(); "
        "s.plan_primitive; print(sorted(m for m in sys.modules if m.startswith('bosdyn')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == "[]"


def test_missing_bosdyn_names_the_extra() -> None:
    code = (
        "import sys; sys.modules['bosdyn'] = None; sys.modules['bosdyn.client'] = None\n"
        "from spotlight.errors import MissingDependencyError\n"
        "import spotlight.robot.spot as s\n"
        "try:\n    s.build_stow_command()\nexcept MissingDependencyError as e:\n    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert "spotlight[spot]" in out.stdout


# -- plans ------------------------------------------------------------------------------------
def _x_axes(T: Transform) -> np.ndarray:
    return T.rotation[:, 0]


def test_push_plan_matches_the_authors_sequence() -> None:
    p = MotionPrimitive(MotionType.TRANSLATION, WALL.normal, WALL.center, label="top push")
    plan = plan_primitive(p, WALL)
    assert plan.kind is PrimitiveKind.PUSH
    assert plan.tool == "tip"  # the lower jaw's tip touches the switch
    kinds = [(s.kind, s.name) for s in plan.steps]
    assert kinds == [
        (StepKind.MOVE, "approach"),
        (StepKind.IMPEDANCE, "press"),
        (StepKind.MOVE, "retreat"),
    ]
    approach, press, retreat = plan.steps
    assert approach.gripper == 1.0  # the claw opens during the approach (one command)
    np.testing.assert_allclose(approach.poses[0].translation, [0.95, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(press.poses[0].translation, [1.04, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(retreat.poses[0].translation, [0.90, 0.0, 1.0], atol=1e-12)
    assert press.times_s == (6.0,)
    assert press.check == "press"
    for step in (approach, press, retreat):
        np.testing.assert_allclose(_x_axes(step.poses[0]), [1.0, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(step.poses[0].rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    assert press.contact
    assert not approach.contact
    assert plan.label == "top push"


def test_the_press_holds_the_papers_8_n_without_spring_stretch_reaching_the_cap() -> None:
    c = SpotConfig()
    plan = plan_primitive(
        MotionPrimitive(MotionType.TRANSLATION, WALL.normal, WALL.center), WALL, c
    )
    press = plan.steps[1]
    k_x = press.push_stiffness
    assert k_x == c.push_stiffness_n_per_m
    # With the jaw tip on the estimated surface: feed-forward + spring pull = 8 N (the paper's).
    depth = float(np.linalg.norm(press.poses[0].translation - WALL.center))
    assert press.wrench[0] + k_x * depth == pytest.approx(8.0, abs=1e-9)
    assert press.wrench[1:] == (0.0,) * 5
    # A wall 2 cm nearer than estimated (a pose error) still presses far below the 20 N cap.
    assert press.wrench[0] + k_x * (depth + 0.02) < 0.6 * c.max_force_n
    # The old hand-frame tool 4 cm behind the jaw tip with the full 200 N/m spring hit the cap.
    assert 8.0 + c.stiffness[0] * (depth + 0.04) > c.max_force_n - 1e-9


def test_the_tool_frame_is_the_jaw_tip_from_the_sdk_example() -> None:
    c = SpotConfig()
    assert c.wrist_tform_tool_m == WRIST_TFORM_JAW_TIP_M == (0.23589, 0.0, -0.03943)
    forward = c.wrist_tform_tool_m[0] - c.wrist_tform_hand_m[0]
    assert forward == pytest.approx(0.0403, abs=1e-4)  # ~4 cm ahead of the hand frame
    assert c.wrist_tform_tool_m[2] == pytest.approx(-0.039, abs=1e-3)  # 3.9 cm lower
    assert c.contact_offset_z_m == 0.0


def test_push_at_an_offset_origin_and_z_offset() -> None:
    # A rocker/toggle half or a multi-gang button: the primitive origin is the contact point.
    origin = WALL.center + np.array([0.0, 0.0, 0.015])
    p = MotionPrimitive(MotionType.TRANSLATION, WALL.normal, origin, label="toggle top")
    plan = plan_primitive(p, WALL, SpotConfig(contact_offset_z_m=0.045))
    press = plan.steps[1]
    np.testing.assert_allclose(press.poses[0].translation, [1.04, 0.0, 1.06], atol=1e-12)


@pytest.mark.parametrize("axis_sign", [1.0, -1.0], ids=["axis=+n", "axis=-n"])
def test_turn_is_plus_70_degrees_about_the_approach_axis(axis_sign: float) -> None:
    p = MotionPrimitive(MotionType.ROTATION, axis_sign * WALL.normal, WALL.center, label="turn")
    c = SpotConfig()
    plan = plan_primitive(p, WALL, c)
    assert plan.kind is PrimitiveKind.TURN
    assert [s.name for s in plan.steps] == ["approach", "turn", "retreat"]
    approach, turn, retreat = plan.steps
    assert approach.gripper == 0.0  # a fist, as the authors closed the claw in front
    assert turn.check == "turn"
    np.testing.assert_allclose(approach.poses[0].translation, [0.955, 0.0, 1.0], atol=1e-12)
    grip, turned = turn.poses
    np.testing.assert_allclose(grip.translation, [1.0 + c.turn_depth_m, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(turned.translation, grip.translation, atol=1e-12)
    # grip → turned is exactly R_x(+70°) in the tool frame, tool x = the approach axis (-normal).
    np.testing.assert_allclose(grip.rotation[:, 0], -WALL.normal, atol=1e-12)
    a = math.radians(70.0)
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    np.testing.assert_allclose(grip.rotation.T @ turned.rotation, Rx, atol=1e-12)
    # Seen from the robot (looking along +x), tool z (up) turns towards world -y: clockwise.
    assert turned.rotation[1, 2] < -0.9
    np.testing.assert_allclose(retreat.poses[0].translation, [0.85, 0.0, 1.0], atol=1e-12)
    assert turn.times_s[-1] == 6.0


def test_toggle_plan_sweeps_about_the_in_plane_axis() -> None:
    lateral = np.array([0.0, 1.0, 0.0])
    p = MotionPrimitive(MotionType.ROTATION, lateral, WALL.center, label="toggle")
    cfg = SpotConfig()
    plan = plan_primitive(p, WALL, cfg)
    assert classify_primitive(p, WALL) is PrimitiveKind.TOGGLE
    sweep = next(s for s in plan.steps if s.kind is StepKind.IMPEDANCE)
    r = cfg.toggle_lever_m
    total = math.radians(cfg.toggle_lead_deg + cfg.toggle_angle_deg)
    for T in sweep.poses:  # every sweep pose stays on the lever-tip circle around the pivot
        assert np.linalg.norm(T.translation - WALL.center) == pytest.approx(r)
        assert T.translation[1] == pytest.approx(0.0)
    first = plan.steps[1].poses[0].translation - WALL.center
    last = sweep.poses[-1].translation - WALL.center
    angle = math.acos(np.clip(first @ last / (r * r), -1, 1))
    assert angle == pytest.approx(total)
    assert sweep.times_s[-1] == cfg.toggle_duration_s
    assert list(sweep.times_s) == sorted(sweep.times_s)


def test_pulls_are_planned_and_types_are_checked() -> None:
    pull = MotionPrimitive(MotionType.TRANSLATION, -WALL.normal, WALL.center)
    plan = plan_primitive(pull, WALL)
    assert plan.kind is PrimitiveKind.PULL
    assert plan.tool == "hand"
    assert [s.name for s in plan.steps] == [
        "approach",
        "reach",
        "grasp",
        "drag",
        "release",
        "retreat",
    ]
    swing = MotionPrimitive(MotionType.ROTATION, [0.0, 0.0, 1.0], [1.0, -0.6, 1.0])
    assert classify_primitive(swing, WALL) is PrimitiveKind.SWING
    slide = MotionPrimitive(MotionType.TRANSLATION, [0.0, 1.0, 0.0], WALL.center)
    with pytest.raises(UnsupportedPrimitiveError) as err:
        plan_primitive(slide, WALL)
    assert err.value.argument == "primitive"
    with pytest.raises(InvalidInputError) as err:
        plan_primitive("push", WALL)  # type: ignore[arg-type]
    assert err.value.argument == "primitive"
    with pytest.raises(InvalidInputError) as err:
        plan_primitive(pull, (0, 0, 1))  # type: ignore[arg-type]
    assert err.value.argument == "at"


@given(
    st.tuples(*(st.floats(-1, 1) for _ in range(3))).filter(lambda v: np.linalg.norm(v) > 1e-2),
    st.tuples(*(st.floats(-1, 1) for _ in range(3))).filter(lambda v: np.linalg.norm(v) > 1e-2),
)
def test_tool_pose_is_right_handed_with_x_along_the_request(x: tuple, up: tuple) -> None:
    T = tool_pose_facing(np.zeros(3), np.array(x), np.array(up))
    xa = np.array(x) / np.linalg.norm(x)
    np.testing.assert_allclose(T.rotation[:, 0], xa, atol=1e-9)
    assert np.linalg.det(T.rotation) == pytest.approx(1.0)


def test_reach_violations() -> None:
    body = Transform.from_rt(np.eye(3), [0.0, 0.0, 0.5])
    near = Transform.from_rt(np.eye(3), [0.9, 0.0, 0.7])  # 0.61 m from the shoulder
    far = Transform.from_rt(np.eye(3), [2.0, 0.0, 0.7])
    kw = {"shoulder_in_body": (0.292, 0.0, 0.188), "min_reach_m": 0.15, "max_reach_m": 0.85}
    assert reach_violations([near], body, **kw) == []
    msgs = reach_violations([near, far], body, **kw)
    assert len(msgs) == 1
    assert msgs[0].startswith("target 1")


@pytest.mark.parametrize(
    "module",
    ["", "._builders", "._config", "._feedback", "._images", "._plan", "._robot", "._sdk"],
    ids=lambda m: m or "spot",
)
def test_all_resolves(module: str) -> None:
    """(The order of ``__all__`` is checked for every module by tests/test_package.py.)"""
    import importlib

    mod = importlib.import_module("spotlight.robot.spot" + module)
    for name in mod.__all__:
        assert hasattr(mod, name), name


@pytest.mark.parametrize(
    ("answer", "kinds"),
    [
        (
            {
                "switch_type": "push_button",
                "button_count": 1,
                "arrangement": "single",
                "symbol_hint": "none",
            },
            ["push"],
        ),
        (
            {
                "switch_type": "rocker",
                "button_count": 1,
                "arrangement": "single",
                "symbol_hint": "top_bottom",
            },
            ["push", "push"],
        ),
        (
            {
                "switch_type": "rotary",
                "button_count": 1,
                "arrangement": "single",
                "symbol_hint": "none",
            },
            ["turn"],
        ),
        (
            {
                "switch_type": "toggle",
                "button_count": 1,
                "arrangement": "single",
                "symbol_hint": "none",
            },
            ["toggle"],
        ),
    ],
    ids=["push", "rocker", "rotary", "toggle"],
)
def test_affordance_primitives_map_to_spot_motions(answer: dict, kinds: list[str]) -> None:
    affordance = pytest.importorskip("spotlight.affordance")
    prims = affordance.motion_primitives(affordance.SwitchAffordance(**answer), WALL)
    assert [classify_primitive(p, WALL).value for p in prims] == kinds
    for p in prims:
        plan = plan_primitive(p, WALL)
        assert plan.steps
