"""The hand-written VLM answer corpus (tests/data/vlm_answers): its shape, and the parsers on it.

The dev half is what the phrase tables were tuned on: every row must parse as intended. The test
half was written before the last round of tuning and is the reported figure
(``benchmarks/affordance_parse.py``); here it must accept nothing that should be refused and read
every field as intended (the ``assumed`` marking is allowed to differ on a few answers, see
docs/affordance.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from spotlight.affordance import parse_affordance, parse_state_change
from spotlight.affordance._answers import (
    AFFORDANCE_FIELDS,
    ARRANGEMENTS,
    CHANGES,
    SWITCH_TYPES,
    SYMBOL_HINTS,
)
from spotlight.errors import VLMResponseError

CORPUS = Path(__file__).resolve().parent.parent / "data" / "vlm_answers"


def _load(name: str) -> list[dict[str, Any]]:
    text = (CORPUS / f"{name}.jsonl").read_text(encoding="utf-8")
    return [json.loads(line) for line in text.splitlines() if line.strip()]


DEV, TEST = _load("dev"), _load("test")
STATE_DEV, STATE_TEST = _load("state_dev"), _load("state_test")


def _outcome(row: dict[str, Any]) -> str:
    """``read``, ``assumed_wrong``, ``misread``, ``refused``, ``wrong_reason``, ``false_refusal``
    or ``false_accept``."""
    try:
        aff = parse_affordance(row["answer"])
    except VLMResponseError as exc:
        if "refuse" not in row:
            return "false_refusal"
        return "refused" if row["refuse"] in str(exc) else "wrong_reason"
    if "refuse" in row:
        return "false_accept"
    if any(getattr(aff, f) != row["expect"][f] for f in AFFORDANCE_FIELDS):
        return "misread"
    return "read" if sorted(aff.assumed) == row["expect"]["assumed"] else "assumed_wrong"


def test_corpus_is_large_varied_and_covers_every_value() -> None:
    rows = DEV + TEST
    assert len(rows) >= 300
    assert len({r["id"] for r in rows}) == len(rows)
    assert len({r["answer"] for r in rows}) >= 0.97 * len(rows)
    styles = {r["style"] for r in TEST}
    assert {"gpt-4o", "claude", "gemini", "qwen-vl", "llama-3.2-vision", "llava"} <= styles
    for half in (DEV, TEST):
        expects = [r["expect"] for r in half if "expect" in r]
        assert {e["switch_type"] for e in expects} == set(SWITCH_TYPES)
        assert {e["button_count"] for e in expects} == {1, 2, 3, 4}
        assert {e["arrangement"] for e in expects} == set(ARRANGEMENTS)
        assert {e["symbol_hint"] for e in expects} == set(SYMBOL_HINTS)
        assert sum("refuse" in r for r in half) >= 15
    assumed = {f for r in rows if "expect" in r for f in r["expect"]["assumed"]}
    assert assumed == set(AFFORDANCE_FIELDS)
    assert {r["expect"] for r in STATE_DEV + STATE_TEST if "expect" in r} == set(CHANGES)


@pytest.mark.parametrize("row", DEV, ids=[r["id"] for r in DEV])
def test_dev_answer_parses_as_intended(row: dict[str, Any]) -> None:
    assert _outcome(row) in ("read", "refused")


def test_held_out_half_accepts_nothing_it_should_refuse_and_reads_every_field() -> None:
    outcomes = [_outcome(r) for r in TEST]
    assert outcomes.count("false_accept") == 0
    assert outcomes.count("misread") == 0
    assert outcomes.count("false_refusal") == 0
    assert (outcomes.count("read") + outcomes.count("refused")) / len(TEST) >= 0.95


def _state(row: dict[str, Any]) -> str:
    try:
        return parse_state_change(row["answer"]).change
    except VLMResponseError:
        return "refuse"


@pytest.mark.parametrize("row", STATE_DEV, ids=[r["id"] for r in STATE_DEV])
def test_dev_lamp_answer_parses_as_intended(row: dict[str, Any]) -> None:
    assert _state(row) == row.get("expect", "refuse")


def test_held_out_lamp_answers_never_give_a_wrong_verdict() -> None:
    got = [(_state(r), r.get("expect", "refuse")) for r in STATE_TEST]
    assert all(g in (w, "refuse") for g, w in got)  # a refusal is re-asked; a wrong verdict is not
    assert sum(g == w for g, w in got) / len(got) >= 0.85
