"""Parsers: ≥ 40 affordance phrasings, state-change verdicts, failures, and property tests."""

from __future__ import annotations

import contextlib
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spotlight.affordance import (
    StateChange,
    SwitchAffordance,
    parse_affordance,
    parse_state_change,
)
from spotlight.affordance._answers import ARRANGEMENTS, CHANGES, SWITCH_TYPES, SYMBOL_HINTS
from spotlight.errors import InvalidInputError, VLMResponseError

P, R, ROT, TOG, NOT = "push_button", "rocker", "rotary", "toggle", "not_a_switch"

AFFORDANCE_CASES: list[tuple[str, str, tuple[str, int, str, str]]] = [
    # --- the authors' comma format, exactly as their prompt asks, and variants -----------------
    (
        "paper-double-side-topbot",
        "push button switch, double, buttons side-by-side, top/bot push",
        (P, 2, "side_by_side", "top_bottom"),
    ),
    (
        "paper-single-none",
        "push button switch, single, none, no symbols present",
        (P, 1, "single", "none"),
    ),
    (
        "paper-single-center",
        "push button switch, single, buttons side-by-side, center push",
        (P, 1, "single", "center"),
    ),
    (
        "paper-double-stacked",
        "push button switch, double, buttons stacked vertically, no symbols present",
        (P, 2, "stacked", "none"),
    ),
    (
        "paper-stacked-leftright",
        "push button switch, double, buttons stacked vertically, left/right push",
        (P, 2, "stacked", "left_right"),
    ),
    (
        "paper-rotating",
        "rotating switch, single, none, no symbols present",
        (ROT, 1, "single", "none"),
    ),
    ("paper-none", "none, none, none, no symbols present", (NOT, 1, "single", "none")),
    (
        "paper-upper-case",
        "Push Button Switch, Double, Buttons Side-By-Side, Top/Bot Push.",
        (P, 2, "side_by_side", "top_bottom"),
    ),
    (
        "paper-quoted-newline",
        '"push button switch, single, none, left/right push"\n',
        (P, 1, "single", "left_right"),
    ),
    ("paper-old-vocab", "rocker, double, horizontal, no symbols", (R, 2, "side_by_side", "none")),
    ("paper-old-vertical", "push button, double, vertical, none", (P, 2, "stacked", "none")),
    (
        "paper-spaces",
        "push button switch ,  single , none , top/bot push",
        (P, 1, "single", "top_bottom"),
    ),
    # --- strict JSON, fenced, embedded, authors' keys -------------------------------------------
    (
        "json-strict",
        '{"switch_type": "push_button", "button_count": 2, "arrangement": "side_by_side", "symbol_hint": "none"}',
        (P, 2, "side_by_side", "none"),
    ),
    (
        "json-fenced",
        '```json\n{"switch_type": "rocker", "button_count": 1, "arrangement": "single", "symbol_hint": "top_bottom"}\n```',
        (R, 1, "single", "top_bottom"),
    ),
    (
        "json-fence-no-lang",
        '```\n{"switch_type":"rotary","button_count":1,"arrangement":"single","symbol_hint":"none"}\n```',
        (ROT, 1, "single", "none"),
    ),
    (
        "json-in-prose",
        'Sure! Here is my answer: {"switch_type": "toggle", "button_count": 1, "arrangement": "single", "symbol_hint": "none"} Let me know.',
        (TOG, 1, "single", "none"),
    ),
    (
        "json-authors-keys",
        json.dumps(
            {
                "button type": "push button switch",
                "button count": "double",
                "button position (wrt. other button!)": "buttons stacked vertically",
                "interaction inference from symbols": "center push",
            }
        ),
        (P, 2, "stacked", "center"),
    ),
    (
        "json-synonym-values",
        '{"type": "Push-Button", "count": "two", "layout": "side by side", "symbols": "no symbols"}',
        (P, 2, "side_by_side", "none"),
    ),
    (
        "json-nested",
        '{"answer": {"switch_type": "push_button", "button_count": 4, "arrangement": "grid", "symbol_hint": "none"}}',
        (P, 4, "grid", "none"),
    ),
    (
        "json-count-string",
        '{"switch_type": "rocker", "button_count": "3", "arrangement": "side-by-side", "symbol_hint": "top/bottom"}',
        (R, 3, "side_by_side", "top_bottom"),
    ),
    (
        "json-not-a-switch",
        '{"switch_type": "not_a_switch", "button_count": 0, "arrangement": "none", "symbol_hint": "none"}',
        (NOT, 1, "single", "none"),
    ),
    (
        "json-rotating-words",
        '{"switch_type": "turn knob", "button_count": "single", "arrangement": "single", "symbol_hint": "none"}',
        (ROT, 1, "single", "none"),
    ),
    # --- key: value lines ------------------------------------------------------------------------
    (
        "kv-lines",
        "button type: rocker switch\nbutton count: 2\nbutton position: side-by-side\nsymbols: none",
        (R, 2, "side_by_side", "none"),
    ),
    (
        "kv-bullets",
        "- Switch type: push button\n- Button count: one\n- Arrangement: single\n- Symbol hint: centre push",
        (P, 1, "single", "center"),
    ),
    # --- natural language -----------------------------------------------------------------------
    (
        "nl-two-gang-rocker",
        "It's a two-gang rocker, the paddles sit next to each other, and there are no symbols.",
        (R, 2, "side_by_side", "none"),
    ),
    ("nl-single-push", "A single push button with no markings.", (P, 1, "single", "none")),
    ("nl-rotary-dimmer", "This is a rotary dimmer knob.", (ROT, 1, "single", "none")),
    ("nl-turn-knob", "I see a turn knob mounted on a white plate.", (ROT, 1, "single", "none")),
    ("nl-rotating", "The switch is rotating: a single dial.", (ROT, 1, "single", "none")),
    (
        "nl-not-a-switch",
        "This is not a light switch, it is a power socket.",
        (NOT, 1, "single", "none"),
    ),
    ("nl-dont-think", "I don't think this is a light switch at all.", (NOT, 1, "single", "none")),
    (
        "nl-doesnt-look",
        "It doesn't look like a switch; more like a thermostat.",
        (NOT, 1, "single", "none"),
    ),
    (
        "nl-generic-buttons",
        "A light switch with two buttons next to each other, no symbols.",
        (P, 2, "side_by_side", "none"),
    ),
    ("nl-socket", "The image shows a power outlet.", (NOT, 1, "single", "none")),
    (
        "nl-negated-toggle",
        "It is not a toggle, it's a rocker with up/down arrows, a single paddle.",
        (R, 1, "single", "top_bottom"),
    ),
    ("nl-stacked", "Two push buttons stacked vertically; no symbols.", (P, 2, "stacked", "none")),
    (
        "nl-one-above-other",
        "There are 2 push-buttons, one above the other, without any symbols.",
        (P, 2, "stacked", "none"),
    ),
    ("nl-toggle-lever", "A toggle switch with a single lever.", (TOG, 1, "single", "none")),
    ("nl-grid", "Four push buttons arranged in a 2x2 grid, plain.", (P, 4, "grid", "none")),
    (
        "nl-double-arrows",
        "A double push button switch, buttons side by side, each with arrows pointing up and down.",
        (P, 2, "side_by_side", "top_bottom"),
    ),
    (
        "nl-press-top-or-bottom",
        "It is a rocker switch with one paddle; press the top or bottom half to switch.",
        (R, 1, "single", "top_bottom"),
    ),
    (
        "nl-left-right",
        "A single rocker; the symbols say press the left or right side.",
        (R, 1, "single", "left_right"),
    ),
    (
        "nl-center-dot",
        "A small push button with a dot in the centre: press in the middle.",
        (P, 1, "single", "center"),
    ),
    (
        "nl-three-gang",
        "Three rocker switches in a horizontal row, no visible markings.",
        (R, 3, "side_by_side", "none"),
    ),
    (
        "nl-markdown",
        "**Type:** rocker\n**Buttons:** 2\n**Layout:** stacked\n**Symbols:** none",
        (R, 2, "stacked", "none"),
    ),
    (
        "nl-dual",
        "Dual paddles, positioned horizontally, with ON/OFF markings at the top and bottom.",
        (R, 2, "side_by_side", "top_bottom"),
    ),
    (
        "nl-twin-push",
        "A twin push-button switch, the buttons are beside each other. No symbols present.",
        (P, 2, "side_by_side", "none"),
    ),
    (
        "nl-pair",
        "A pair of push buttons on top of each other with no icons.",
        (P, 2, "stacked", "none"),
    ),
    (
        "nl-decora",
        "Looks like a Decora-style paddle switch, one paddle, unmarked.",
        (R, 1, "single", "none"),
    ),
    (
        "nl-rocker-push-words",
        "A rocker switch (you push one half), single, up/down arrow symbols.",
        (R, 1, "single", "top_bottom"),
    ),
    ("nl-knob-twist", "You twist it: it's a knob.", (ROT, 1, "single", "none")),
    (
        "nl-flip",
        "This is a flip switch with one lever, flicked up or down.",
        (TOG, 1, "single", "none"),
    ),
    (
        "nl-curly-quotes",
        "It\u2019s a \u201cpush button\u201d \u2014 one button, no symbols.",
        (P, 1, "single", "none"),
    ),
]


@pytest.mark.parametrize(
    ("text", "expected"), [c[1:] for c in AFFORDANCE_CASES], ids=[c[0] for c in AFFORDANCE_CASES]
)
def test_parse_affordance(text: str, expected: tuple[str, int, str, str]) -> None:
    aff = parse_affordance(text)
    assert (aff.switch_type, aff.button_count, aff.arrangement, aff.symbol_hint) == expected


def test_at_least_40_distinct_phrasings() -> None:
    assert len({c[1] for c in AFFORDANCE_CASES}) >= 40
    assert len({c[0] for c in AFFORDANCE_CASES}) == len(AFFORDANCE_CASES)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty"),
        ("   \n", "empty"),
        ("I cannot tell from this image.", "switch_type"),
        ("It's either a toggle or a knob, one of them, no symbols.", "ambiguous"),
        ('{"switch_type": "purple thing", "button_count": 1}', "switch_type"),
        (
            '{"switch_type": "rocker", "button_count": 7, "arrangement": "single", "symbol_hint": "none"}',
            "outside 1..4",
        ),
        (
            '{"switch_type": "rocker", "button_count": 2, "arrangement": "single", "symbol_hint": "none"}',
            "arrangement",
        ),
        ("Two buttons or three buttons side by side, no symbols, push buttons.", "button_count"),
        ("A single push button, up/down arrows and left/right arrows.", "symbol_hint"),
    ],
    ids=[
        "empty",
        "blank",
        "no-info",
        "two-types",
        "json-bad-type",
        "json-count-7",
        "json-contradiction",
        "two-counts",
        "two-symbols",
    ],
)
def test_parse_affordance_refuses_to_guess(text: str, fragment: str) -> None:
    with pytest.raises(VLMResponseError) as info:
        parse_affordance(text)
    assert info.value.raw == text
    assert fragment in str(info.value)


DEFAULT_CASES: list[tuple[str, str, tuple[str, int, str, str], set[str]]] = [
    (
        "no-count",
        "It's a rocker switch.",
        (R, 1, "single", "none"),
        {"button_count", "symbol_hint"},
    ),
    (
        "no-arrangement",
        "Two push buttons, no symbols.",
        (P, 2, "side_by_side", "none"),
        {"arrangement"},
    ),
    (
        "no-arrangement-left-right",
        "Two push buttons with left and right arrows.",
        (P, 2, "stacked", "left_right"),
        {"arrangement"},
    ),
    (
        "no-arrangement-four",
        "Four push buttons, no symbols.",
        (P, 4, "grid", "none"),
        {"arrangement"},
    ),
    ("no-symbol", "A single push button.", (P, 1, "single", "none"), {"symbol_hint"}),
    (
        "issue-stacked-pair",
        "A stacked pair of push buttons.",
        (P, 2, "stacked", "none"),
        {"symbol_hint"},
    ),
    (
        "count-from-layout",
        "Rockers in a 2x2 grid.",
        (R, 4, "grid", "none"),
        {"button_count", "symbol_hint"},
    ),
    (
        "no-type",
        "A switch with two buttons next to each other, no symbols.",
        (P, 2, "side_by_side", "none"),
        {"switch_type"},
    ),
    (
        "paper-double-none",
        "push button switch, double, none, top/bot push",
        (P, 2, "side_by_side", "top_bottom"),
        {"arrangement"},
    ),
    (
        "paper-multi",
        "push button switch, multi, none, no symbols present",
        (P, 2, "side_by_side", "none"),
        {"button_count", "arrangement"},
    ),
    (
        "prose-several",
        "Several rockers side by side, no symbols.",
        (R, 2, "side_by_side", "none"),
        {"button_count"},
    ),
    (
        "json-partial",
        '{"switch_type": "rotary"}',
        (ROT, 1, "single", "none"),
        {"button_count", "symbol_hint"},
    ),
    ("stated", "A single rocker with up/down arrows.", (R, 1, "single", "top_bottom"), set()),
]


@pytest.mark.parametrize(
    ("text", "expected", "assumed"),
    [c[1:] for c in DEFAULT_CASES],
    ids=[c[0] for c in DEFAULT_CASES],
)
def test_omitted_fields_take_the_documented_defaults(
    text: str, expected: tuple[str, int, str, str], assumed: set[str]
) -> None:
    aff = parse_affordance(text)
    assert (aff.switch_type, aff.button_count, aff.arrangement, aff.symbol_hint) == expected
    assert aff.assumed == assumed


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("I'm sorry, I can't make out the switch in this picture.", "switch_type"),
        ("I can't see a button here.", "switch_type"),
        ('{"symbol_hint": "none"}', "switch_type"),
        ("It is a rocker. Actually, it is a toggle. Or maybe a knob.", "switch_type"),
        ("This is a single rocker. It has two rockers side by side.", "button_count"),
        ("Type: rocker\nButtons: 2\nButtons: 3", "button_count"),
    ],
    ids=[
        "cannot-tell",
        "cannot-see",
        "json-no-switch",
        "two-after-correction",
        "single-and-two",
        "kv-twice",
    ],
)
def test_answers_that_name_no_switch_or_contradict_themselves_are_refused(
    text: str, fragment: str
) -> None:
    with pytest.raises(VLMResponseError) as info:
        parse_affordance(text)
    assert info.value.raw == text
    assert str(info.value).startswith(fragment)
    assert repr(text)[:20] in str(info.value)  # the message quotes the answer


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "It's a rocker. Actually, it's a push button with one button, no symbols.",
            (P, 1, "single", "none"),
        ),
        ("Not a rocker — it's a push button, one button, unmarked.", (P, 1, "single", "none")),
        (
            "There are two — no, three — push buttons in a row, no symbols.",
            (P, 3, "side_by_side", "none"),
        ),
        (
            "A rocker switch... wait, no, a toggle with one lever and no labels.",
            (TOG, 1, "single", "none"),
        ),
    ],
    ids=["actually", "not-x-its-y", "dash-no", "wait-no"],
)
def test_corrections_replace_what_came_before(
    text: str, expected: tuple[str, int, str, str]
) -> None:
    aff = parse_affordance(text)
    assert (aff.switch_type, aff.button_count, aff.arrangement, aff.symbol_hint) == expected
    assert aff.assumed == frozenset()


def test_assumed_is_validated_serialised_and_left_out_of_the_schema() -> None:
    aff = parse_affordance("Two push buttons.")
    assert aff.model_dump()["assumed"] == ["arrangement", "symbol_hint"]
    assert SwitchAffordance.model_validate(aff.model_dump()) == aff
    assert "assumed" not in SwitchAffordance.json_schema()["properties"]
    assert "(assumed: arrangement, symbol_hint)" in aff.describe()
    with pytest.raises(ValueError, match="assumed"):
        SwitchAffordance(
            switch_type=R,
            button_count=1,
            arrangement="single",
            symbol_hint="none",
            assumed={"colour"},
        )


def test_parse_affordance_non_str() -> None:
    with pytest.raises(InvalidInputError) as err:
        parse_affordance(None)  # type: ignore[arg-type]
    assert err.value.argument == "text"


STATE_CASES: list[tuple[str, str, str]] = [
    (
        "paper-option1",
        "The lamp was dark before and now glows. 1. lamp goes from off to on",
        "off_to_on",
    ),
    (
        "paper-option2",
        "The bulb was lit in the first image and is dark in the second. Option 2: lamp goes from on to off.",
        "on_to_off",
    ),
    (
        "paper-option3",
        "The brightness difference is due to exposure. 3: lamp state does not change",
        "no_change",
    ),
    ("bare-digit", "3", "no_change"),
    ("verdict-line", "The shade is bright now.\nVERDICT: off_to_on", "off_to_on"),
    ("verdict-markdown", "Explanation here.\n**Verdict:** on_to_off", "on_to_off"),
    ("json", '{"change": "no_change"}', "no_change"),
    ("json-fenced", '```json\n{"change": "off_to_on"}\n```', "off_to_on"),
    ("json-synonym", '{"state_change": "turned off"}', "on_to_off"),
    ("turned-on", "The lamp turned on.", "off_to_on"),
    ("switched-off", "It was switched off.", "on_to_off"),
    ("remains-off", "The lamp remains off in both images.", "no_change"),
    ("did-not-turn-on", "The lamp did not turn on; only the exposure changed.", "no_change"),
    (
        "uncertain",
        "Hard to tell because of the exposure difference. Verdict: uncertain",
        "uncertain",
    ),
    ("cannot-determine", "I cannot determine whether the lamp changed.", "uncertain"),
    ("arrow", "off -> on", "off_to_on"),
    ("unicode-arrow", "State: on \u2192 off", "on_to_off"),
    # the authors' parser counted this answer three times (digits 1 and 3 plus the phrase)
    (
        "double-count",
        "Comparing image 1 and image 3 of the series, the lamp goes from off to on.",
        "off_to_on",
    ),
    (
        "final-statement-wins",
        "At first glance it seems the lamp turned on, but that is ambient light. Lamp state does not change.",
        "no_change",
    ),
    ("lit-up", "The lamp lit up in the second image.", "off_to_on"),
    ("went-dark", "After the switch the lamp went dark.", "on_to_off"),
    ("no-change", "No change.", "no_change"),
    ("on-now", "The lamp was off before and is on now.", "off_to_on"),
    ("off-now", "It was lit in the first photo; the lamp is dark now.", "on_to_off"),
    ("uncertain-json", '{"change": "uncertain"}', "uncertain"),
]


@pytest.mark.parametrize(
    ("text", "expected"), [c[1:] for c in STATE_CASES], ids=[c[0] for c in STATE_CASES]
)
def test_parse_state_change(text: str, expected: str) -> None:
    out = parse_state_change(text)
    assert isinstance(out, StateChange)
    assert out.change == expected


@pytest.mark.parametrize(
    "text",
    [
        "",
        "The lamp is a nice floor lamp.",
        '{"change": "maybe-ish purple"}',
        "Final answer: the lamp turned on and turned off.",
        '{"change": true}',
    ],
    ids=["empty", "no-verdict", "json-unknown", "two-verdicts", "json-bool"],
)
def test_parse_state_change_refuses(text: str) -> None:
    with pytest.raises(VLMResponseError) as info:
        parse_state_change(text)
    assert info.value.raw == text


def test_state_change_properties() -> None:
    assert StateChange(change="off_to_on").delta == 1
    assert StateChange(change="off_to_on").changed
    assert StateChange(change="on_to_off").delta == -1
    assert StateChange(change="no_change").delta == 0
    assert not StateChange(change="uncertain").changed


def test_schema_roundtrip_all_values() -> None:
    """Every value the schema allows parses back to itself (what SimulatedVLM sends with a schema)."""
    for st_ in SWITCH_TYPES:
        for arr in ARRANGEMENTS:
            for sym in SYMBOL_HINTS:
                for n in (1, 2, 4):
                    if (n == 1) != (arr == "single"):
                        continue
                    text = json.dumps(
                        {
                            "switch_type": st_,
                            "button_count": n,
                            "arrangement": arr,
                            "symbol_hint": sym,
                        }
                    )
                    aff = parse_affordance(text)
                    if st_ != "not_a_switch":
                        assert (
                            aff.switch_type,
                            aff.button_count,
                            aff.arrangement,
                            aff.symbol_hint,
                        ) == (st_, n, arr, sym)
                    else:
                        assert aff.switch_type == "not_a_switch"
    for ch in CHANGES:
        assert parse_state_change(json.dumps({"change": ch})).change == ch
    schema = SwitchAffordance.json_schema()
    assert schema["required"] == ["switch_type", "button_count", "arrangement", "symbol_hint"]
    assert schema["properties"]["button_count"] == {
        "description": "Number of buttons, paddles or knobs (1-4).",
        "maximum": 4,
        "minimum": 1,
        "type": "integer",
    }
    assert "$defs" not in json.dumps(schema)


VOCAB = st.sampled_from(
    [
        "push",
        "button",
        "rocker",
        "knob",
        "toggle",
        "two",
        "single",
        "double",
        "side-by-side",
        "stacked",
        "top/bot",
        "left/right",
        "center",
        "no symbols",
        "not",
        "a",
        "{",
        "}",
        '"switch_type":',
        ":",
        ",",
        "```",
        "json",
        "option",
        "1",
        "2",
        "3",
        "off",
        "on",
        "to",
        "turned",
        "verdict",
        "\n",
        "grid",
        "2x2",
    ]
)
TEXTS = st.one_of(st.text(max_size=300), st.lists(VOCAB, max_size=40).map(" ".join))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=TEXTS)
def test_parsers_raise_only_vlm_response_error(text: str) -> None:
    for parse in (parse_affordance, parse_state_change):
        try:
            out = parse(text)
        except VLMResponseError as exc:
            raw = exc.raw
        else:
            raw = text
            assert isinstance(out, (SwitchAffordance, StateChange))
        assert raw == text


@settings(max_examples=100, deadline=None)
@given(
    obj=st.recursive(
        st.one_of(
            st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True), st.text(max_size=20)
        ),
        lambda children: st.one_of(
            st.lists(children, max_size=4),
            st.dictionaries(
                st.sampled_from(
                    [
                        "switch_type",
                        "button_count",
                        "arrangement",
                        "symbol_hint",
                        "change",
                        "type",
                        "x",
                    ]
                ),
                children,
                max_size=5,
            ),
        ),
        max_leaves=20,
    )
)
def test_parsers_on_arbitrary_json(obj: object) -> None:
    text = json.dumps(obj)
    for parse in (parse_affordance, parse_state_change):
        with contextlib.suppress(VLMResponseError):
            parse(text)


def test_pathological_inputs() -> None:
    for text in [
        "{" * 5000,
        "[" * 5000 + "]" * 5000,
        '{"button_count": ' + "9" * 5000 + "}",
        "a" * 20000,
        "\x00\x01\ufffd",
    ]:
        for parse in (parse_affordance, parse_state_change):
            with pytest.raises(VLMResponseError):
                parse(text)
