"""Typed answers and prompts."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from spotlight.affordance import (
    StateChange,
    SwitchAffordance,
    affordance_prompt,
    parse_affordance,
    state_change_prompt,
)
from spotlight.affordance._prompts import (
    AFFORDANCE_PROMPT,
    PAPER_AFFORDANCE_PROMPT,
    PAPER_STATE_CHANGE_PROMPT,
    STATE_CHANGE_PROMPT,
)
from spotlight.errors import InvalidInputError


def test_normalisation_and_validation() -> None:
    a = SwitchAffordance(
        switch_type="rocker", button_count=1, arrangement="side_by_side", symbol_hint="none"
    )
    assert a.arrangement == "single"
    b = SwitchAffordance(
        switch_type="not_a_switch", button_count=3, arrangement="grid", symbol_hint="center"
    )
    assert (b.button_count, b.arrangement, b.symbol_hint) == (1, "single", "none")
    with pytest.raises(ValidationError):
        SwitchAffordance(
            switch_type="rocker", button_count=2, arrangement="single", symbol_hint="none"
        )
    with pytest.raises(ValidationError):
        SwitchAffordance(
            switch_type="lever", button_count=1, arrangement="single", symbol_hint="none"
        )  # type: ignore[arg-type]
    with pytest.raises(ValidationError):
        SwitchAffordance(
            switch_type="rocker", button_count=5, arrangement="grid", symbol_hint="none"
        )
    with pytest.raises(ValidationError):
        StateChange(change="maybe")  # type: ignore[arg-type]
    assert SwitchAffordance.model_validate_json(a.model_dump_json()) == a


def test_paper_prompt_verbatim() -> None:
    assert PAPER_AFFORDANCE_PROMPT == (
        "Describe light switch: button type (push button switch/rotating switch/none), button count "
        "(single/double/none), button position (wrt. other button!) (buttons stacked vertically/buttons "
        "side-by-side/none), interaction inference from symbols (top/bot push/left/right push/center "
        "push/no symbols present). Format: <button type>, <button count>, <button position (wrt. other "
        "button!)>, <interaction inference from symbols>. answer all lower case, use no extra characters"
    )
    assert PAPER_STATE_CHANGE_PROMPT.startswith("tell me if the lamps light: on/off state changes.")
    assert "\\different eposure" in PAPER_STATE_CHANGE_PROMPT
    assert "Finish off your answer with the most fitting option" in PAPER_STATE_CHANGE_PROMPT


def test_default_prompts_list_the_vocabulary() -> None:
    for v in (
        "push_button",
        "rocker",
        "rotary",
        "toggle",
        "not_a_switch",
        "side_by_side",
        "stacked",
        "grid",
        "top_bottom",
        "left_right",
        "center",
    ):
        assert f'"{v}"' in AFFORDANCE_PROMPT
    for v in ("off_to_on", "on_to_off", "no_change", "uncertain", "VERDICT:", "exposure"):
        assert v in STATE_CHANGE_PROMPT
    # the example in the default prompt is itself a valid answer
    example = AFFORDANCE_PROMPT.split("Example: ")[1].splitlines()[0]
    assert parse_affordance(example).button_count == 2


def test_variants() -> None:
    assert affordance_prompt("paper") == PAPER_AFFORDANCE_PROMPT
    assert state_change_prompt() == STATE_CHANGE_PROMPT
    with pytest.raises(InvalidInputError) as err:
        affordance_prompt("fancy")  # type: ignore[arg-type]
    assert err.value.argument == "variant"
