"""The switch models: geometry of each model and its canonical affordance description."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, get_args

import numpy as np

from spotlight.errors import InvalidInputError
from spotlight.geometry import orthonormal_basis
from spotlight.sim._models import RGB, Button, SwitchElement, SwitchModel

__all__ = ["SWITCH_MODELS", "ModelAffordance", "make_switch", "model_affordance"]

SWITCH_MODELS: tuple[str, ...] = get_args(SwitchModel)


@dataclass(frozen=True, slots=True)
class ModelAffordance:
    """What a (perfect) VLM should say about a switch model, in the agreed vocabulary."""

    switch_type: str  # push_button | rocker | rotary | toggle | not_a_switch
    button_count: int
    arrangement: str  # single | side_by_side | stacked | grid
    symbol_hint: str  # top_bottom | left_right | center | none


_AFFORDANCE: dict[str, ModelAffordance] = {
    "push_single": ModelAffordance("push_button", 1, "single", "none"),
    "push_double_side": ModelAffordance("push_button", 2, "side_by_side", "none"),
    "push_double_stacked": ModelAffordance("push_button", 2, "stacked", "none"),
    "rocker_arrows": ModelAffordance("rocker", 1, "single", "top_bottom"),
    "rotary_knob": ModelAffordance("rotary", 1, "single", "none"),
    "toggle_lever": ModelAffordance("toggle", 1, "single", "none"),
    "push_black": ModelAffordance("push_button", 1, "single", "none"),
    "push_small": ModelAffordance("push_button", 1, "single", "center"),
    "multi_gang": ModelAffordance("push_button", 4, "grid", "none"),
}

NOT_A_SWITCH = ModelAffordance("not_a_switch", 1, "single", "none")

# (plate w, plate h), [(dx, dy, bw, bh, action, symbol)], protrusion; dx lateral to the viewer's
# right, dy up, metres.
_Part = tuple[float, float, float, float, str, str]
_GEOMETRY: dict[str, tuple[tuple[float, float], list[_Part], float]] = {
    "push_single": ((0.085, 0.085), [(0, 0, 0.056, 0.056, "toggle", "none")], 0.004),
    "push_double_side": (
        (0.085, 0.085),
        [(-0.0145, 0, 0.027, 0.056, "toggle", "none"), (0.0145, 0, 0.027, 0.056, "toggle", "none")],
        0.004,
    ),
    "push_double_stacked": (
        (0.085, 0.085),
        [(0, 0.0145, 0.056, 0.027, "toggle", "none"), (0, -0.0145, 0.056, 0.027, "toggle", "none")],
        0.004,
    ),
    "rocker_arrows": ((0.085, 0.085), [(0, 0, 0.054, 0.06, "rocker", "arrows")], 0.006),
    "rotary_knob": ((0.085, 0.085), [(0, 0, 0.038, 0.038, "turn", "line")], 0.02),
    "toggle_lever": ((0.07, 0.115), [(0, 0, 0.012, 0.026, "lever", "none")], 0.022),
    "push_black": ((0.085, 0.085), [(0, 0, 0.056, 0.056, "toggle", "none")], 0.003),
    "push_small": ((0.052, 0.052), [(0, 0, 0.032, 0.032, "toggle", "dot")], 0.004),
    "multi_gang": (
        (0.15, 0.15),
        [
            (sx * 0.034, sy * 0.034, 0.058, 0.058, "toggle", "none")
            for sy in (1, -1)
            for sx in (-1, 1)
        ],
        0.004,
    ),
}

_DEFAULT_COLORS: dict[str, tuple[RGB, RGB]] = {
    "push_black": ((0.045, 0.045, 0.05), (0.06, 0.06, 0.065)),
    "toggle_lever": ((0.93, 0.91, 0.86), (0.78, 0.78, 0.8)),
    "rotary_knob": ((0.9, 0.9, 0.88), (0.86, 0.86, 0.84)),
}


def model_affordance(model: str) -> ModelAffordance:
    """The canonical affordance of a switch model (``not_a_switch`` for unknown names)."""
    return _AFFORDANCE.get(model, NOT_A_SWITCH)


def make_switch(
    element_id: str,
    model: str,
    center: Any,
    normal: Any,
    *,
    plate_color: RGB | None = None,
    button_color: RGB | None = None,
    scale: float = 1.0,
    state: bool = False,
) -> SwitchElement:
    """Build a :class:`SwitchElement` of ``model`` with its casing front centred at ``center``.

    Args:
        element_id: Id of the element; buttons are ``"<element_id>/b<k>"``.
        model: One of :data:`SWITCH_MODELS`.
        center: (3,) world point, centre of the casing's front face.
        normal: (3,) outward unit normal of the mounting surface.
        plate_color: Casing colour (RGB in [0, 1]); default per model.
        button_color: Button colour; default per model.
        scale: Uniform size factor (1 = the catalogue size).
        state: Initial state of every button.

    Raises:
        InvalidInputError: For an unknown ``model``.
    """
    if model not in _GEOMETRY:
        raise InvalidInputError(
            f"model: unknown switch model {model!r}; known: {list(SWITCH_MODELS)}", argument="model"
        )
    (pw, ph), parts, protrusion = _GEOMETRY[model]
    pc, bc = _DEFAULT_COLORS.get(model, ((0.93, 0.93, 0.91), (0.96, 0.96, 0.94)))
    pc = plate_color if plate_color is not None else pc
    bc = button_color if button_color is not None else bc
    lat, ver, n = orthonormal_basis(normal)
    c = np.asarray(center, dtype=np.float64)
    right = lat  # lateral = up × normal is the viewer's right when facing the wall
    buttons = []
    for k, (dx, dy, bw, bh, action, symbol) in enumerate(parts):
        prot = protrusion * scale
        if action == "lever":
            bcen = c + scale * (dx * right + dy * ver)  # pivot on the plate front
        else:
            bcen = c + scale * (dx * right + dy * ver) + prot * n
        buttons.append(
            Button(
                button_id=f"{element_id}/b{k}",
                action=action,
                center=(float(bcen[0]), float(bcen[1]), float(bcen[2])),
                size=(bw * scale, bh * scale),
                protrusion=prot,
                press_direction=(float(-n[0]), float(-n[1]), float(-n[2])),
                state=state,
                symbol=symbol,
            )
        )
    return SwitchElement(
        element_id=element_id,
        model=model,
        center=(float(c[0]), float(c[1]), float(c[2])),
        normal=(float(n[0]), float(n[1]), float(n[2])),
        plate_size=(pw * scale, ph * scale),
        plate_depth=0.01 * (0.6 + 0.4 * scale),
        plate_color=pc,
        button_color=bc,
        buttons=buttons,
    )
