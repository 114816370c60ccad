"""vlm_answer's texts read back as the affordance they were made from, in every style."""

from __future__ import annotations

import itertools

import pytest

from spotlight.affordance import SwitchAffordance, parse_affordance
from spotlight.errors import InvalidInputError
from spotlight.testing import vlm_answer

AFFORDANCES = [
    SwitchAffordance(switch_type=t, button_count=n, arrangement=a, symbol_hint=s)
    for t, (n, a), s in itertools.product(
        ["push_button", "rocker", "rotary", "toggle"],
        [(1, "single"), (2, "side_by_side"), (2, "stacked")],
        ["top_bottom", "left_right", "center", "none"],
    )
    if not (t in ("rotary", "toggle") and s != "none")
]


@pytest.mark.parametrize("style", ["json", "authors", "key_value", "markdown", "prose"])
def test_every_style_parses_back(style: str) -> None:
    for seed, affordance in enumerate(AFFORDANCES):
        text = vlm_answer(affordance, style=style, seed=seed)  # type: ignore[arg-type]
        assert parse_affordance(text) == affordance, text


def test_not_a_switch_and_errors() -> None:
    nothing = SwitchAffordance(
        switch_type="not_a_switch", button_count=1, arrangement="single", symbol_hint="none"
    )
    assert parse_affordance(vlm_answer(nothing, style="prose")) == nothing
    with pytest.raises(InvalidInputError) as err:
        vlm_answer(nothing, style="haiku")  # type: ignore[arg-type]
    assert err.value.argument == "style"
    with pytest.raises(InvalidInputError) as err:
        vlm_answer("rocker")  # type: ignore[arg-type]
    assert err.value.argument == "affordance"


def test_wording_repeats_for_a_seed_and_varies_across_seeds() -> None:
    a = AFFORDANCES[5]
    assert vlm_answer(a, style="prose", seed=1) == vlm_answer(a, style="prose", seed=1)
    assert len({vlm_answer(a, style="prose", seed=s) for s in range(10)}) > 1
