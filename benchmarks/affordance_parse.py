"""How well ``parse_affordance`` reads VLM answers written in prose: the hand-written corpus.

Reads ``tests/data/vlm_answers/{dev,test}.jsonl`` (one answer per line: the text, its style, and
either the intended parse — the four fields plus the fields the parser must mark as assumed — or
``refuse`` with the field the refusal must name). The dev half is what the phrase tables were tuned
on; the test half was written first, in other phrasings, and is the reported figure.

Prints, per split: answers read as intended (the four fields *and* the assumed set), answers with
the right fields but a wrong assumed set, answers misread, answers refused that should be read,
answers accepted that should be refused, refusals that name the wrong field, and the mean parse
time. Writes ``benchmarks/results/affordance_parse.json``.

Also reads ``state_{dev,test}.jsonl`` (lamp before/after answers: the intended
``StateChange.change`` or ``refuse``) and reports ``parse_state_change`` the same way.

Usage: ``python benchmarks/affordance_parse.py [--split test|dev|both] [--show-failures]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

from _common import print_table, write_result

from spotlight.affordance import parse_affordance, parse_state_change
from spotlight.errors import VLMResponseError

CORPUS = Path(__file__).resolve().parent.parent / "tests" / "data" / "vlm_answers"
_FIELDS = ("switch_type", "button_count", "arrangement", "symbol_hint")


def load(split: str) -> list[dict[str, Any]]:
    """The corpus rows of one split (``dev`` or ``test``)."""
    lines = (CORPUS / f"{split}.jsonl").read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def judge(row: dict[str, Any]) -> tuple[str, str]:
    """``(outcome, detail)`` of parsing one corpus row.

    Outcomes: ``read`` (as intended), ``assumed_wrong`` (fields right, assumed set wrong),
    ``misread``, ``false_refusal``, ``refused`` (as intended), ``wrong_reason`` (refused but the
    message does not name the expected field), ``false_accept``.
    """
    try:
        aff = parse_affordance(row["answer"])
    except VLMResponseError as exc:
        if "refuse" not in row:
            return "false_refusal", str(exc)[:160]
        return ("refused", "") if row["refuse"] in str(exc) else ("wrong_reason", str(exc)[:160])
    got = {f: getattr(aff, f) for f in _FIELDS}
    assumed = sorted(getattr(aff, "assumed", frozenset()))
    if "refuse" in row:
        return "false_accept", f"{got} assumed={assumed}"
    want = {f: row["expect"][f] for f in _FIELDS}
    if got != want:
        return "misread", f"got {got}, want {want}"
    if assumed != sorted(row["expect"]["assumed"]):
        return "assumed_wrong", f"assumed {assumed}, want {row['expect']['assumed']}"
    return "read", ""


def evaluate(split: str, *, show_failures: bool) -> dict[str, Any]:
    """Parse every row of ``split``; counts per outcome, rates and mean time."""
    rows = load(split)
    outcomes: Counter[str] = Counter()
    failures: list[dict[str, str]] = []
    t0 = time.perf_counter()
    for row in rows:
        outcome, detail = judge(row)
        outcomes[outcome] += 1
        if outcome not in ("read", "refused"):
            failures.append({"id": row["id"], "outcome": outcome, "detail": detail})
    per_us = (time.perf_counter() - t0) / max(len(rows), 1) * 1e6
    n_refuse = sum("refuse" in r for r in rows)
    good = outcomes["read"] + outcomes["refused"]
    figures: dict[str, Any] = {
        "answers": len(rows),
        "should_read": len(rows) - n_refuse,
        "should_refuse": n_refuse,
        "as_intended": good,
        "as_intended_rate": good / max(len(rows), 1),
        "fields_as_intended": good + outcomes["assumed_wrong"],
        "fields_as_intended_rate": (good + outcomes["assumed_wrong"]) / max(len(rows), 1),
        "outcomes": dict(sorted(outcomes.items())),
        "false_accepts": outcomes["false_accept"],
        "mean_parse_us": per_us,
        "styles": sorted({r["style"] for r in rows}),
    }
    if show_failures:
        for f in failures:
            print(f"  {f['id']} {f['outcome']}: {f['detail']}")
    figures["failure_ids"] = [f["id"] for f in failures]
    return figures


def evaluate_state(split: str, *, show_failures: bool) -> dict[str, Any]:
    """``parse_state_change`` on ``state_<split>.jsonl``: verdicts as intended, false accepts."""
    rows = load(f"state_{split}")
    good = false_accepts = false_refusals = 0
    failures: list[str] = []
    for row in rows:
        try:
            got = parse_state_change(row["answer"]).change
        except VLMResponseError:
            got = "refuse"
        want = row.get("expect", "refuse")
        good += got == want
        false_accepts += want == "refuse" and got != "refuse"
        false_refusals += want != "refuse" and got == "refuse"
        if got != want:
            failures.append(row["id"])
            if show_failures:
                print(f"  {row['id']}: got {got}, want {want}: {row['answer'][:80]!r}")
    return {
        "answers": len(rows),
        "as_intended": good,
        "as_intended_rate": good / max(len(rows), 1),
        "false_accepts": false_accepts,
        "false_refusals": false_refusals,
        "failure_ids": failures,
    }


def main(argv: list[str] | None = None) -> int:
    """Evaluate the chosen split(s), print a table, write the result file."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", choices=("test", "dev", "both"), default="test")
    ap.add_argument("--show-failures", action="store_true")
    args, _ = ap.parse_known_args(argv)
    splits = ("dev", "test") if args.split == "both" else (args.split,)
    figures = {s: evaluate(s, show_failures=args.show_failures) for s in splits}
    table = [
        {
            "split": s,
            "answers": f["answers"],
            "as intended": f"{f['as_intended']} ({100 * f['as_intended_rate']:.1f} %)",
            "fields as intended": f"{100 * f['fields_as_intended_rate']:.1f} %",
            "misread": f["outcomes"].get("misread", 0),
            "assumed wrong": f["outcomes"].get("assumed_wrong", 0),
            "false refusals": f["outcomes"].get("false_refusal", 0),
            "false accepts": f["false_accepts"],
            "wrong reason": f["outcomes"].get("wrong_reason", 0),
            "µs/answer": round(f["mean_parse_us"]),
        }
        for s, f in figures.items()
    ]
    print_table(table, title="parse_affordance on the hand-written corpus (tuned on dev)")
    state = {s: evaluate_state(s, show_failures=args.show_failures) for s in splits}
    print_table(
        [
            {
                "split": s,
                "answers": f["answers"],
                "as intended": f"{f['as_intended']} ({100 * f['as_intended_rate']:.1f} %)",
                "false refusals": f["false_refusals"],
                "false accepts": f["false_accepts"],
            }
            for s, f in state.items()
        ],
        title="parse_state_change on the lamp answers (tuned on dev)",
    )
    figures = {"affordance": figures, "state_change": state}
    path = write_result("affordance_parse", figures)
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
