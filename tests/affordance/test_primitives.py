"""motion_primitives: the authors' table in the element's own frame."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight import types as core_types
from spotlight.affordance import SwitchAffordance, motion_primitives
from spotlight.errors import AffordanceError, InvalidInputError
from spotlight.geometry import orthonormal_basis
from spotlight.types import ElementPose, MotionPrimitive, MotionType

D = 0.015


def aff(t: str, n: int, arr: str, sym: str) -> SwitchAffordance:
    return SwitchAffordance(switch_type=t, button_count=n, arrangement=arr, symbol_hint=sym)  # type: ignore[arg-type]


# A wall facing world -x (normal (-1, 0, 0)): lateral = up × n = (0, -1, 0); vertical = (0, 0, 1).
WALL = ElementPose([2.0, 0.5, 1.2], [-1.0, 0.0, 0.0])


def offsets(prims: list[MotionPrimitive], pose: ElementPose = WALL) -> set[tuple[float, float]]:
    """(lateral, vertical) offsets of the origins in units of D, in the element frame."""
    lat, ver, _ = orthonormal_basis(pose.normal)
    return {
        (
            round(float((p.origin - pose.center) @ lat) / D, 6),
            round(float((p.origin - pose.center) @ ver) / D, 6),
        )
        for p in prims
    }


def test_reexported_not_redefined() -> None:
    from spotlight.affordance import _primitives as prim_mod

    assert prim_mod.MotionPrimitive is core_types.MotionPrimitive
    assert prim_mod.MotionType is core_types.MotionType


TABLE = [
    # the authors' rows (original-implementation §1.4)
    ("single-topbot", aff("push_button", 1, "single", "top_bottom"), {(0, 1), (0, -1)}),
    ("single-leftright", aff("push_button", 1, "single", "left_right"), {(1, 0), (-1, 0)}),
    ("single-center", aff("push_button", 1, "single", "center"), {(0, 0)}),
    ("single-none", aff("push_button", 1, "single", "none"), {(0, 0)}),
    (
        "double-side-topbot",
        aff("push_button", 2, "side_by_side", "top_bottom"),
        {(1, 1), (1, -1), (-1, 1), (-1, -1)},
    ),
    ("double-side-none", aff("push_button", 2, "side_by_side", "none"), {(1, 0), (-1, 0)}),
    ("double-side-center", aff("push_button", 2, "side_by_side", "center"), {(1, 0), (-1, 0)}),
    ("double-stacked-none", aff("push_button", 2, "stacked", "none"), {(0, 1), (0, -1)}),
    (
        "double-stacked-leftright",
        aff("push_button", 2, "stacked", "left_right"),
        {(1, 1), (1, -1), (-1, 1), (-1, -1)},
    ),
    # extensions
    ("rocker-single", aff("rocker", 1, "single", "none"), {(0, 1), (0, -1)}),
    ("rocker-leftright", aff("rocker", 1, "single", "left_right"), {(1, 0), (-1, 0)}),
    ("grid-none", aff("push_button", 4, "grid", "none"), {(1, 1), (1, -1), (-1, 1), (-1, -1)}),
    ("triple-side", aff("push_button", 3, "side_by_side", "none"), {(2, 0), (0, 0), (-2, 0)}),
]


@pytest.mark.parametrize(("a", "expected"), [t[1:] for t in TABLE], ids=[t[0] for t in TABLE])
def test_push_table(a: SwitchAffordance, expected: set[tuple[float, float]]) -> None:
    prims = motion_primitives(a, WALL)
    assert len(prims) == len(expected)
    assert offsets(prims) == {(float(x), float(y)) for x, y in expected}
    for p in prims:
        assert p.type is MotionType.TRANSLATION
        np.testing.assert_allclose(p.axis, WALL.normal)  # push along -normal, into the wall
        assert p.label


def test_offsets_in_world_for_wall_facing_minus_x() -> None:
    """For the authors' setup (normal ≈ world -x) the offsets are world y/z, as in their table."""
    prims = motion_primitives(aff("push_button", 2, "side_by_side", "top_bottom"), WALL)
    deltas = {tuple(np.round((p.origin - WALL.center) / D, 6)) for p in prims}
    assert deltas == {(0.0, sy, sz) for sy in (1.0, -1.0) for sz in (1.0, -1.0)}
    labels = {p.label for p in prims}
    assert "left button, top push" in labels
    assert "right button, bottom push" in labels


@pytest.mark.parametrize("yaw_deg", [0, 37, 90, 180, 255])
def test_offsets_follow_the_wall(yaw_deg: float) -> None:
    """The authors' world-frame offsets were wrong for other walls; ours rotate with the element."""
    yaw = np.deg2rad(yaw_deg)
    normal = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    pose = ElementPose([1.0, -2.0, 1.1], normal)
    prims = motion_primitives(aff("push_button", 2, "side_by_side", "none"), pose)
    for p in prims:
        d = p.origin - pose.center
        assert abs(d @ normal) < 1e-12  # on the wall plane
        assert abs(d[2]) < 1e-12  # side by side = horizontal
        assert np.linalg.norm(d) == pytest.approx(D)


def test_tilted_element_stays_in_plane() -> None:
    n = np.array([-0.8, 0.1, 0.3])
    pose = ElementPose([0, 0, 1], n)
    for p in motion_primitives(aff("rocker", 2, "side_by_side", "top_bottom"), pose):
        assert abs((p.origin - pose.center) @ pose.normal) < 1e-12


def test_rotary_turns_about_normal() -> None:
    (p,) = motion_primitives(aff("rotary", 1, "single", "none"), WALL)
    assert p.type is MotionType.ROTATION
    np.testing.assert_allclose(p.axis, WALL.normal)
    np.testing.assert_allclose(p.origin, WALL.center)


def test_toggle_rotates_about_lateral_axis() -> None:
    (p,) = motion_primitives(aff("toggle", 1, "single", "none"), WALL)
    assert p.type is MotionType.ROTATION
    assert abs(p.axis @ WALL.normal) < 1e-12  # orthogonal to the normal, as the paper notes
    np.testing.assert_allclose(np.abs(p.axis), [0, 1, 0], atol=1e-12)  # horizontal lever axis
    (q,) = motion_primitives(aff("toggle", 1, "single", "left_right"), WALL)
    np.testing.assert_allclose(np.abs(q.axis), [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize(
    ("a", "fragment"),
    [
        (aff("not_a_switch", 1, "single", "none"), "not a switch"),
        (aff("push_button", 2, "side_by_side", "left_right"), "arrangement='side_by_side'"),
        (aff("push_button", 2, "stacked", "top_bottom"), "symbol_hint='top_bottom'"),
        (aff("rocker", 2, "stacked", "none"), "switch_type='rocker'"),
        (aff("push_button", 3, "grid", "none"), "grid of 3"),
        (aff("push_button", 4, "grid", "top_bottom"), "grid"),
    ],
    ids=[
        "not-a-switch",
        "side-leftright",
        "stacked-topbot",
        "stacked-rocker",
        "grid-3",
        "grid-symbols",
    ],
)
def test_unsupported_combinations(a: SwitchAffordance, fragment: str) -> None:
    with pytest.raises(AffordanceError) as info:
        motion_primitives(a, WALL)
    assert fragment in str(info.value)


def test_bad_arguments() -> None:
    a = aff("push_button", 1, "single", "none")
    with pytest.raises(InvalidInputError) as err:
        motion_primitives(a, WALL, offset=0)
    assert err.value.argument == "offset"
    with pytest.raises(InvalidInputError) as err:
        motion_primitives(a, WALL, up=(0, 0, 0))
    assert err.value.argument == "up"
    with pytest.raises(InvalidInputError) as err:
        motion_primitives(a, (0, 0, 0))  # type: ignore[arg-type]
    assert err.value.argument == "pose"
    with pytest.raises(InvalidInputError) as err:
        motion_primitives({"switch_type": "rocker"}, WALL)  # type: ignore[arg-type]
    assert err.value.argument == "affordance"


def test_custom_offset_scales() -> None:
    prims = motion_primitives(aff("push_button", 1, "single", "top_bottom"), WALL, offset=0.02)
    assert {round(float(p.origin[2] - WALL.center[2]), 9) for p in prims} == {0.02, -0.02}


ALL = st.builds(
    lambda t, n, arr, sym: (t, n, arr, sym),
    st.sampled_from(["push_button", "rocker", "rotary", "toggle", "not_a_switch"]),
    st.integers(1, 4),
    st.sampled_from(["single", "side_by_side", "stacked", "grid"]),
    st.sampled_from(["top_bottom", "left_right", "center", "none"]),
)


@settings(max_examples=200, deadline=None)
@given(combo=ALL, nx=st.floats(-1, 1), ny=st.floats(-1, 1), nz=st.floats(-0.9, 0.9))
def test_every_combination_maps_or_names_itself(
    combo: tuple[str, int, str, str], nx: float, ny: float, nz: float
) -> None:
    t, n, arr, sym = combo
    if (n == 1) != (arr == "single"):
        return
    if np.linalg.norm([nx, ny, nz]) < 1e-3:
        return
    pose = ElementPose([0, 0, 1], [nx, ny, nz])
    a = aff(t, n, arr, sym)
    try:
        prims = motion_primitives(a, pose)
    except AffordanceError as exc:
        message = str(exc)
    else:
        message = ""
    if message:
        assert t in message
        return
    assert 1 <= len(prims) <= 8
    assert len({tuple(p.origin) for p in prims}) == len(prims) or t in ("rotary", "toggle")
    for p in prims:
        assert np.linalg.norm(p.origin - pose.center) <= 3 * 2 * 0.015 + 1e-9
