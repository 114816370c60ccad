"""From a :class:`SwitchAffordance` and an :class:`~spotlight.types.ElementPose` to motion primitives.

The paper's table (``original-implementation.md`` §1.4), with the offsets applied in the
element's **own** frame instead of world y/z:

* ``lateral = normalise(up × normal)`` (to the left when facing the wall),
  ``vertical = normal × lateral`` (up on a wall), from :func:`spotlight.geometry.orthonormal_basis`.
* Button centres: ``single`` → the element centre; ``side_by_side`` with *n* buttons → *n* points
  along ``lateral`` spaced ``2·offset`` apart (two buttons: centre ± offset); ``stacked`` → the same
  along ``vertical``; ``grid`` (4 buttons) → the four points centre ± offset·lateral ± offset·vertical.
* Per button: ``push_button`` pushes its centre, or its two halves when the symbols say
  ``top_bottom`` / ``left_right``; ``rocker`` always pushes its two halves (``top_bottom`` unless
  the symbols say ``left_right``); ``rotary`` is one rotation about the normal; ``toggle`` is one
  rotation about the lateral axis (about the vertical axis when the symbols say ``left_right``).
* Pushes are ``TRANSLATION`` primitives with ``axis = normal`` (the gripper moves along
  ``-axis``); their origin is the contact point.

Halves along the same axis as the button row would land on the neighbouring button; those
combinations (e.g. two side-by-side buttons with ``left_right`` symbols, the case the authors log
as "NOT EXPECTED") raise :class:`~spotlight.errors.AffordanceError` naming the combination, as do
``not_a_switch`` and a ``grid`` of other than four buttons.
"""

from __future__ import annotations

from typing import Any

from spotlight._checks import as_unit_vector, check_positive
from spotlight._typing import Vec3
from spotlight.affordance._answers import SwitchAffordance
from spotlight.errors import AffordanceError, InvalidInputError
from spotlight.geometry import orthonormal_basis
from spotlight.types import ElementPose, MotionPrimitive, MotionType

__all__ = ["DEFAULT_OFFSET", "motion_primitives"]

DEFAULT_OFFSET = 0.015
"""Metres: half the 3 cm gripper width, the authors' offset for every eccentric press."""


def _combination(aff: SwitchAffordance) -> str:
    return (
        f"switch_type={aff.switch_type!r}, button_count={aff.button_count}, "
        f"arrangement={aff.arrangement!r}, symbol_hint={aff.symbol_hint!r}"
    )


def _button_centres(
    aff: SwitchAffordance, center: Vec3, lateral: Vec3, vertical: Vec3, offset: float
) -> list[tuple[str, Vec3]]:
    n = aff.button_count
    if aff.arrangement == "single":
        return [("", center)]
    if aff.arrangement == "grid":
        if n != 4:
            raise AffordanceError(
                f"no motion mapping for a grid of {n} buttons ({_combination(aff)}); "
                "a grid needs 4 buttons (2×2)"
            )
        return [
            (f"{vn}-{hn} button", center + sv * offset * vertical + sh * offset * lateral)
            for vn, sv in (("top", 1.0), ("bottom", -1.0))
            for hn, sh in (("left", 1.0), ("right", -1.0))
        ]
    axis = lateral if aff.arrangement == "side_by_side" else vertical
    # side_by_side: left to right as seen facing the wall (lateral points left); stacked: top down.
    steps = [(n - 1) / 2 - i for i in range(n)]
    names = (
        _row_names(n, ("left", "right"))
        if aff.arrangement == "side_by_side"
        else _row_names(n, ("top", "bottom"))
    )
    return [
        (f"{name} button", center + s * 2.0 * offset * axis)
        for name, s in zip(names, steps, strict=True)
    ]


def _row_names(n: int, ends: tuple[str, str]) -> list[str]:
    if n == 2:
        return list(ends)
    if n == 3:
        return [ends[0], "middle", ends[1]]
    return [f"{i + 1}/{n} ({ends[0]} first)" for i in range(n)]


def _halves_axis(aff: SwitchAffordance) -> str | None:
    """``"vertical"``, ``"lateral"`` or ``None`` (press the centre) for a push-type switch."""
    if aff.symbol_hint == "top_bottom":
        return "vertical"
    if aff.symbol_hint == "left_right":
        return "lateral"
    if aff.switch_type == "rocker":
        return "vertical"
    return None


def motion_primitives(
    affordance: SwitchAffordance,
    pose: ElementPose,
    *,
    offset: float = DEFAULT_OFFSET,
    up: Any = (0.0, 0.0, 1.0),
) -> list[MotionPrimitive]:
    """Turn an affordance into the motion primitives ``φ(t, a, o)`` that operate the element.

    Args:
        affordance: The typed VLM answer.
        pose: World-frame element centre (m) and outward unit normal.
        offset: Metres from a button centre to the point pressed for an eccentric push; also
            half the spacing of neighbouring buttons. Default: half the 3 cm gripper width.
        up: (3,) world "up" used to orient the element frame (``lateral = up × normal``).

    Returns:
        One primitive per distinct action, all in the world frame: pushes (``TRANSLATION``,
        ``axis = pose.normal``, origin = contact point) or turns (``ROTATION`` about ``axis``
        through the button centre). Each carries a ``label`` such as ``"left button, top push"``.

    Raises:
        AffordanceError: For ``not_a_switch`` and for combinations the table does not cover; the
            message names the combination.
        InvalidInputError: For a non-positive ``offset``, a bad ``up`` or a wrong argument type.

    Examples:
        >>> aff = SwitchAffordance(switch_type="push_button", button_count=1,
        ...                        arrangement="single", symbol_hint="none")
        >>> [p.label for p in motion_primitives(aff, ElementPose([1, 0, 1], [-1, 0, 0]))]
        ['center push']
    """
    if not isinstance(affordance, SwitchAffordance):
        raise InvalidInputError(
            f"affordance: expected a SwitchAffordance, got {type(affordance).__name__}",
            argument="affordance",
        )
    if not isinstance(pose, ElementPose):
        raise InvalidInputError(
            f"pose: expected an ElementPose, got {type(pose).__name__}", argument="pose"
        )
    d = check_positive("offset", offset)
    up_v = as_unit_vector("up", up)
    aff = affordance
    if aff.switch_type == "not_a_switch":
        raise AffordanceError(
            f"no motion mapping: the VLM says this is not a switch ({_combination(aff)})"
        )
    lateral, vertical, normal = orthonormal_basis(pose.normal, up_v)
    centres = _button_centres(aff, pose.center, lateral, vertical, d)

    def label(button: str, action: str) -> str:
        return f"{button}, {action}" if button else action

    out: list[MotionPrimitive] = []
    if aff.switch_type == "rotary":
        for name, c in centres:
            out.append(MotionPrimitive(MotionType.ROTATION, normal, c, label(name, "turn")))
        return out
    if aff.switch_type == "toggle":
        if aff.symbol_hint == "left_right":
            axis, action = vertical, "flip left/right"
        else:
            axis, action = lateral, "flip up/down"
        for name, c in centres:
            out.append(MotionPrimitive(MotionType.ROTATION, axis, c, label(name, action)))
        return out

    halves = _halves_axis(aff)
    row_axis = {"side_by_side": "lateral", "stacked": "vertical"}.get(aff.arrangement)
    if halves is not None and (aff.arrangement == "grid" or halves == row_axis):
        raise AffordanceError(
            f"no motion mapping for {_combination(aff)}: pressing the {'top/bottom' if halves == 'vertical' else 'left/right'} "
            "halves would land on the neighbouring button"
        )
    for name, c in centres:
        if halves is None:
            out.append(
                MotionPrimitive(MotionType.TRANSLATION, normal, c, label(name, "center push"))
            )
        elif halves == "vertical":
            out.append(
                MotionPrimitive(
                    MotionType.TRANSLATION, normal, c + d * vertical, label(name, "top push")
                )
            )
            out.append(
                MotionPrimitive(
                    MotionType.TRANSLATION, normal, c - d * vertical, label(name, "bottom push")
                )
            )
        else:
            out.append(
                MotionPrimitive(
                    MotionType.TRANSLATION, normal, c + d * lateral, label(name, "left push")
                )
            )
            out.append(
                MotionPrimitive(
                    MotionType.TRANSLATION, normal, c - d * lateral, label(name, "right push")
                )
            )
    return out
