"""VLM answer texts for a known affordance, in the styles ``parse_affordance`` must read."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np

from spotlight.errors import InvalidInputError

if TYPE_CHECKING:  # imported when called: spotlight.testing stays light to import
    from spotlight.affordance import SwitchAffordance

__all__ = ["AnswerStyle", "vlm_answer"]

#: ``json``: the schema's JSON; ``authors``: the paper code's comma format; ``key_value``: one
#: ``key: value`` line per field; ``markdown``: a bulleted list in bold; ``prose``: sentences.
AnswerStyle = Literal["json", "authors", "key_value", "markdown", "prose"]

_TYPE_WORDS = {
    "push_button": ("push button switch", "push-button switch", "push button"),
    "rocker": ("rocker switch", "rocker", "rocker-style switch"),
    "rotary": ("rotating switch", "rotary dial", "turn knob"),
    "toggle": ("toggle switch", "toggle lever", "flip toggle"),
    "not_a_switch": ("not a light switch", "no light switch", "not a switch"),
}
_COUNT_WORDS = {1: ("single", "one"), 2: ("double", "two"), 3: ("triple", "three"), 4: ("four",)}
_ARRANGEMENT_WORDS = {
    "single": ("none", "none"),
    "side_by_side": ("buttons side-by-side", "side by side"),
    "stacked": ("buttons stacked vertically", "stacked one above the other"),
    "grid": ("buttons in a 2x2 grid", "arranged in a grid"),
}
_SYMBOL_WORDS = {
    "top_bottom": ("top/bot push", "top/bottom symbols"),
    "left_right": ("left/right push", "left/right symbols"),
    "center": ("center push", "press in the center"),
    "none": ("no symbols present", "no symbols"),
}


def vlm_answer(affordance: SwitchAffordance, *, style: AnswerStyle = "json", seed: int = 0) -> str:
    """An answer a VLM might give for ``affordance``, in ``style``; ``seed`` picks the wording.

    ``parse_affordance`` of the text gives ``affordance`` back, which is what a test of a parser,
    a cache or a pipeline built on a VLM needs.

    Raises:
        InvalidInputError: For an unknown ``style`` or something that is not a SwitchAffordance.

    Examples:
        >>> from spotlight.affordance import SwitchAffordance
        >>> a = SwitchAffordance(switch_type="rocker", button_count=1, arrangement="single",
        ...                      symbol_hint="none")
        >>> vlm_answer(a, style="authors")
        'rocker switch, single, none, no symbols present'
    """
    from spotlight.affordance import SwitchAffordance

    if not isinstance(affordance, SwitchAffordance):
        raise InvalidInputError(
            f"affordance: expected a SwitchAffordance, got {type(affordance).__name__}",
            argument="affordance",
        )
    if style not in get_args(AnswerStyle):
        raise InvalidInputError(
            f"style: expected one of {list(get_args(AnswerStyle))}, got {style!r}", argument="style"
        )
    if style == "json":
        return json.dumps(affordance.model_dump())
    rng = np.random.default_rng(seed)
    a = affordance

    def pick(options: tuple[str, ...]) -> str:
        return options[0] if style == "authors" else options[int(rng.integers(len(options)))]

    kind = pick(_TYPE_WORDS[a.switch_type])
    count = pick(_COUNT_WORDS[a.button_count])
    arrangement = pick(_ARRANGEMENT_WORDS[a.arrangement])
    symbols = pick(_SYMBOL_WORDS[a.symbol_hint])
    if style == "authors":
        return f"{kind}, {count}, {arrangement}, {symbols}"
    fields = {
        "button type": kind,
        "button count": count,
        "button position": arrangement,
        "symbols": symbols,
    }
    if style == "key_value":
        return "\n".join(f"{key}: {value}" for key, value in fields.items())
    if style == "markdown":
        return "Here is what I see:\n\n" + "\n".join(f"- **{k}**: {v}" for k, v in fields.items())
    if a.switch_type == "not_a_switch":
        return f"This is {kind}; it looks like a socket or a blank plate."
    if a.button_count == 1:
        return f"The image shows a {kind} with a single button. There are {symbols}."
    return f"The image shows a {kind} with {count} buttons, {arrangement}. There are {symbols}."
