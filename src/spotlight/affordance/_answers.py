"""Typed VLM answers: what a switch affords and how a lamp changed.

The vocabularies are closed (``Literal`` types) so that an answer is either one of the allowed
values or an error. :meth:`SwitchAffordance.json_schema` and :meth:`StateChange.json_schema` give
flat JSON Schemas (no ``$ref``) for OpenAI-style structured output (``strict`` mode: every
property required, ``additionalProperties: false``).
"""

from __future__ import annotations

from typing import Any, Literal, TypeAlias, get_args

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    field_serializer,
    field_validator,
    model_validator,
)

__all__ = [
    "AFFORDANCE_FIELDS",
    "ARRANGEMENTS",
    "CHANGES",
    "SWITCH_TYPES",
    "SYMBOL_HINTS",
    "Arrangement",
    "Change",
    "StateChange",
    "SwitchAffordance",
    "SwitchType",
    "SymbolHint",
]

SwitchType: TypeAlias = Literal["push_button", "rocker", "rotary", "toggle", "not_a_switch"]
Arrangement: TypeAlias = Literal["single", "side_by_side", "stacked", "grid"]
SymbolHint: TypeAlias = Literal["top_bottom", "left_right", "center", "none"]
Change: TypeAlias = Literal["off_to_on", "on_to_off", "no_change", "uncertain"]

SWITCH_TYPES: tuple[str, ...] = get_args(SwitchType)
ARRANGEMENTS: tuple[str, ...] = get_args(Arrangement)
SYMBOL_HINTS: tuple[str, ...] = get_args(SymbolHint)
CHANGES: tuple[str, ...] = get_args(Change)

#: The four answer fields of :class:`SwitchAffordance` (the names ``assumed`` may hold).
AFFORDANCE_FIELDS: tuple[str, ...] = ("switch_type", "button_count", "arrangement", "symbol_hint")
_MAX_BUTTONS = 4
_NOT_IN_SCHEMA = ("assumed",)  # what the parser knows, not what a VLM is asked for


def _inline_schema(model: type[BaseModel], name: str) -> dict[str, Any]:
    schema = model.model_json_schema()
    props: dict[str, Any] = {}
    for key, prop in schema["properties"].items():
        if key in _NOT_IN_SCHEMA:
            continue
        clean = {k: v for k, v in prop.items() if k not in ("title", "default")}
        props[key] = clean
    return {
        "title": name,
        "type": "object",
        "properties": props,
        "required": list(props),
        "additionalProperties": False,
    }


class SwitchAffordance(BaseModel):
    """What a light switch affords, as read from a close-up image.

    Attributes:
        switch_type: ``push_button``, ``rocker``, ``rotary`` (turn knob / dial), ``toggle`` (lever)
            or ``not_a_switch``.
        button_count: Number of buttons / paddles / knobs, 1 to 4.
        arrangement: How several buttons sit relative to each other: ``single`` (one button),
            ``side_by_side`` (a horizontal row), ``stacked`` (one above the other) or ``grid`` (2×2).
        symbol_hint: What the symbols on the switch suggest: ``top_bottom`` (press the top or bottom
            half), ``left_right`` (left or right half), ``center`` (press the middle) or ``none``.
        assumed: The fields the answer did not state, filled in by the parser's documented
            defaults (see :func:`~spotlight.affordance.parse_affordance`): a subset of
            :data:`AFFORDANCE_FIELDS`, empty when the answer stated everything. Not part of
            :meth:`json_schema` (a VLM is not asked for it); serialised as a sorted list.

    Normalisation (so that equal meanings compare equal): one button implies ``single``;
    ``not_a_switch`` carries ``button_count=1, arrangement="single", symbol_hint="none"``. Several
    buttons described as ``single`` are contradictory and rejected.

    Examples:
        >>> SwitchAffordance(switch_type="push_button", button_count=2,
        ...                  arrangement="side_by_side", symbol_hint="none").button_count
        2
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    switch_type: SwitchType = Field(description="Kind of switch (how it is operated).")
    button_count: int = Field(
        ge=1, le=_MAX_BUTTONS, description="Number of buttons, paddles or knobs (1-4)."
    )
    arrangement: Arrangement = Field(description="How the buttons sit relative to each other.")
    symbol_hint: SymbolHint = Field(
        description="Where the symbols on the switch say to press (none if no symbols)."
    )
    assumed: frozenset[str] = Field(
        default=frozenset(),
        description="Fields the answer left out, filled in by the parser's defaults.",
    )

    @field_validator("assumed")
    @classmethod
    def _known_fields(cls, value: frozenset[str]) -> frozenset[str]:
        unknown = sorted(value - set(AFFORDANCE_FIELDS))
        if unknown:
            raise ValueError(f"assumed: unknown field(s) {unknown}; allowed {AFFORDANCE_FIELDS}")
        return value

    @field_serializer("assumed")
    def _sorted_assumed(self, value: frozenset[str]) -> list[str]:
        return sorted(value)

    @model_validator(mode="before")
    @classmethod
    def _normalise(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        data = dict(data)
        if data.get("switch_type") == "not_a_switch":
            data.update(button_count=1, arrangement="single", symbol_hint="none")
        elif data.get("button_count") == 1:
            data["arrangement"] = "single"
        return data

    @model_validator(mode="after")
    def _consistent(self) -> SwitchAffordance:
        if self.button_count > 1 and self.arrangement == "single":
            raise ValueError(
                f"{self.button_count} buttons cannot have arrangement 'single' "
                "(use side_by_side, stacked or grid)"
            )
        return self

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """A flat JSON Schema for structured output (all fields required, no extra keys)."""
        return _inline_schema(cls, "switch_affordance")

    def describe(self) -> str:
        """A short summary, e.g. ``"push_button ×2 side_by_side, symbols none (assumed: symbol_hint)"``."""
        text = f"{self.switch_type} ×{self.button_count} {self.arrangement}, symbols {self.symbol_hint}"
        return f"{text} (assumed: {', '.join(sorted(self.assumed))})" if self.assumed else text


class StateChange(BaseModel):
    """How a lamp changed between a *before* and an *after* image.

    Attributes:
        change: ``off_to_on``, ``on_to_off``, ``no_change`` or ``uncertain``.

    Examples:
        >>> StateChange(change="off_to_on").delta
        1
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    change: Change = Field(
        description="The lamp's state change from the first to the second image."
    )

    @property
    def changed(self) -> bool:
        """Whether the lamp switched (on→off or off→on)."""
        return self.change in ("off_to_on", "on_to_off")

    @property
    def delta(self) -> int:
        """+1 for off→on, -1 for on→off, 0 otherwise (the authors' encoding)."""
        return {"off_to_on": 1, "on_to_off": -1}.get(self.change, 0)

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """A flat JSON Schema for structured output: ``{"change": <one of CHANGES>}``."""
        return _inline_schema(cls, "state_change")
