"""Prompts: the authors' originals (``PAPER_*``, verbatim, for comparability) and improved defaults.

The defaults spell out every allowed value (the vocabulary of
:class:`~spotlight.affordance.SwitchAffordance` / ``StateChange``), ask for JSON, and, for
the lamp check, warn about exposure and ask for a final verdict line. They work with and without
structured output (``response_format``): the parsers read JSON, the verdict line or prose.
"""

from __future__ import annotations

from typing import Literal, TypeAlias

from spotlight.errors import InvalidInputError

__all__ = [
    "AFFORDANCE_PROMPT",
    "PAPER_AFFORDANCE_ATTRIBUTES",
    "PAPER_AFFORDANCE_PROMPT",
    "PAPER_CLASS_PROMPT",
    "PAPER_STATE_CHANGE_PROMPT",
    "REASK_SUFFIX",
    "STATE_CHANGE_PROMPT",
    "PromptVariant",
    "affordance_prompt",
    "build_paper_affordance_prompt",
    "state_change_prompt",
]

PromptVariant: TypeAlias = Literal["default", "paper"]

PAPER_AFFORDANCE_ATTRIBUTES: dict[str, tuple[str, ...]] = {
    "button type": ("push button switch", "rotating switch", "none"),
    "button count": ("single", "double", "none"),
    "button position (wrt. other button!)": (
        "buttons stacked vertically",
        "buttons side-by-side",
        "none",
    ),
    "interaction inference from symbols": (
        "top/bot push",
        "left/right push",
        "center push",
        "no symbols present",
    ),
}
"""The authors' four attributes and their options, in prompt order (original-implementation §1.2)."""


def build_paper_affordance_prompt(attributes: dict[str, tuple[str, ...]]) -> str:
    """Build a prompt the way the authors did: options joined by "/", keys by ", ", a format line.

    Args:
        attributes: Ordered mapping of attribute name to its options.

    Returns:
        The prompt string.
    """
    listing = ", ".join(f"{key} ({'/'.join(opts)})" for key, opts in attributes.items())
    fmt = ", ".join(f"<{key}>" for key in attributes)
    return (
        f"Describe light switch: {listing}. Format: {fmt}. "
        "answer all lower case, use no extra characters"
    )


PAPER_AFFORDANCE_PROMPT = build_paper_affordance_prompt(PAPER_AFFORDANCE_ATTRIBUTES)
"""The authors' advanced 4-attribute prompt, exactly as their code builds it."""

PAPER_CLASS_PROMPT = (
    "Is this a SINGLE PUSH button light switch (if yes answer 0) OR a DOUBLE PUSH button light "
    "switch (if yes answer 1) OR a ROTATING button light switch (if yes answer 2) OR something "
    "else which is unlikely (if yes answer 3)."
)
"""The authors' simple class prompt (kept in their code, not used by their demos; not parsed here)."""

PAPER_STATE_CHANGE_PROMPT = (
    "tell me if the lamps light: on/off state changes. explain freely in 2 sentence. Try to make "
    "sure that change in light is actually coming from the lamp itself, not \\different eposure "
    "times, saturation or ambient light (All of which are possbile!). Also thereare three "
    "options: 1. lamp goes from off to on. 2. lamp goes from on to off. 3: lamp state does not "
    "change. Finish off your answer with the most fitting option"
)
"""The authors' lamp prompt, verbatim including its typos and stray backslash (§2)."""

AFFORDANCE_PROMPT = """\
The image is a close-up crop of one wall-mounted element, most likely a light switch.
Describe how a robot gripper should operate it. Answer with one JSON object with exactly these keys:

- "switch_type": one of "push_button" (a button or plate pressed in), "rocker" (a paddle that
  tilts when one half is pressed), "rotary" (a knob or dial that is turned), "toggle" (a small
  lever flipped up/down or left/right), "not_a_switch" (anything else: socket, thermostat, frame...).
- "button_count": the number of separately operable buttons, paddles, knobs or levers, 1 to 4.
- "arrangement": "single" (one button), "side_by_side" (buttons in a horizontal row),
  "stacked" (buttons one above the other) or "grid" (four buttons, 2 x 2).
- "symbol_hint": what symbols or markings on the buttons say about where to press:
  "top_bottom" (e.g. up/down arrows: press the top or bottom half), "left_right"
  (press the left or right half), "center" (press the middle) or "none" (no symbols).

Example: {"switch_type": "push_button", "button_count": 2, "arrangement": "side_by_side", "symbol_hint": "none"}
Answer with the JSON object only."""
"""Default affordance prompt: the allowed values spelled out, JSON output."""

STATE_CHANGE_PROMPT = """\
The two images show the same lamp before (first image) and after (second image) a light switch
was operated. Decide whether the lamp itself changed its on/off state.
Be careful: the camera's exposure, white balance and saturation can differ between the images,
and daylight or other lamps can change the ambient light. Only a change of the lamp's own bulb or
shade (glowing vs. not glowing, light cast directly by it) counts.
Explain in at most two sentences, then finish with one line of exactly this form:
VERDICT: <off_to_on | on_to_off | no_change | uncertain>
If you are asked for JSON, answer {"change": "<off_to_on | on_to_off | no_change | uncertain>"}."""
"""Default lamp prompt: one image pair per lamp, exposure caveats, a final verdict line."""

REASK_SUFFIX = (
    "\n\nYour previous answer could not be used ({reason}). Answer again, strictly in the "
    "requested format, using only the allowed values."
)
"""Appended to the prompt when :func:`~spotlight.affordance.predict_affordance` re-asks once."""


def _check_variant(variant: str) -> None:
    if variant not in ("default", "paper"):
        raise InvalidInputError(
            f"variant: expected 'default' or 'paper', got {variant!r}", argument="variant"
        )


def affordance_prompt(variant: PromptVariant = "default") -> str:
    """The affordance prompt for ``variant`` (``"default"`` or the authors' ``"paper"`` prompt).

    Raises:
        InvalidInputError: For an unknown variant.
    """
    _check_variant(variant)
    return AFFORDANCE_PROMPT if variant == "default" else PAPER_AFFORDANCE_PROMPT


def state_change_prompt(variant: PromptVariant = "default") -> str:
    """The lamp before/after prompt for ``variant``.

    Raises:
        InvalidInputError: For an unknown variant.
    """
    _check_variant(variant)
    return STATE_CHANGE_PROMPT if variant == "default" else PAPER_STATE_CHANGE_PROMPT
