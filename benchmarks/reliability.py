"""Reliability benchmark: the VLM answer parsers on adversarial text.

Run: ``python benchmarks/reliability.py [--quick]``. Writes ``benchmarks/results/reliability.json``.

For each adversarial family (long runs of words, brackets, quotes, JSON-ish fragments, fences,
newlines, key-value lines, verdict words...) and each parser it times

* a 1 MB answer: refused before parsing (``VLMResponseError`` naming ``MAX_ANSWER_CHARS``) — the
  issue's bound is 0.5 s;
* answers of ``MAX_ANSWER_CHARS / 2`` and ``MAX_ANSWER_CHARS`` characters (the longest parsed):
  the ratio of the two is ~2 for a linear parser (~4 for a quadratic one).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_result

from spotlight.affordance import parse_affordance, parse_state_change
from spotlight.affordance._parse import MAX_ANSWER_CHARS
from spotlight.errors import VLMResponseError

MB = 1_000_000


def _repeat(piece: str, n: int, *, head: str = "", tail: str = "") -> str:
    body = (piece * (n // max(len(piece), 1) + 1))[: max(n - len(head) - len(tail), 0)]
    return head + body + tail


FAMILIES: dict[str, Callable[[int], str]] = {
    "words": lambda n: _repeat("push button switch ", n),
    "verdict_words": lambda n: _repeat("off to on ", n),
    "negations": lambda n: _repeat("not a ", n),
    "count_words": lambda n: _repeat("two ", n),
    "open_braces": lambda n: _repeat("{", n),
    "json_keys": lambda n: _repeat('{"a":', n),
    "json_fragments": lambda n: _repeat('{"switch_type": "push', n),
    "json_objects": lambda n: _repeat('{"a": 1} ', n),
    "brackets": lambda n: _repeat("[", n),
    "quotes": lambda n: _repeat('"', n),
    "unclosed_fence_tag": lambda n: _repeat("a", n, head="```"),
    "unclosed_fence_blank": lambda n: _repeat(" ", n, head="```", tail="x"),
    "fences": lambda n: _repeat("```json\n{", n),
    "kv_blank_value": lambda n: _repeat(" ", n, head="type: a", tail="x"),
    "kv_lines": lambda n: _repeat("button type: push\n", n),
    "newlines": lambda n: _repeat("\n", n, tail="x"),
    "verdict_lines": lambda n: _repeat("answer\n", n),
    "sentences": lambda n: _repeat(". ", n, tail="x"),
    "trailing_dots": lambda n: _repeat(".", n, tail="x"),
    # json.dumps writes each newline as two characters
    "json_value_newlines": lambda n: json.dumps({"change": _repeat("\n", n // 2 - 20, tail="x")}),
    "json_key_parens": lambda n: json.dumps({_repeat("(", n - 10): 1}),
}
PARSERS: dict[str, Callable[[str], Any]] = {
    "parse_affordance": parse_affordance,
    "parse_state_change": parse_state_change,
}


def _time(parse: Callable[[str], Any], text: str, repeats: int) -> tuple[float, str]:
    best, outcome = float("inf"), ""
    for _ in range(repeats):
        t0 = time.perf_counter()
        try:
            parse(text)
            outcome = "parsed"
        except VLMResponseError as exc:
            outcome = "refused (limit)" if "MAX_ANSWER_CHARS" in str(exc) else "VLMResponseError"
        best = min(best, time.perf_counter() - t0)
    return best, outcome


def main(argv: list[str] | None = None) -> int:
    """Time both parsers on every family; print the table and write the result file."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="one repeat instead of five (best of)")
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else 5
    rows: list[dict[str, Any]] = []
    for family, make in FAMILIES.items():
        big, full, half = make(MB), make(MAX_ANSWER_CHARS), make(MAX_ANSWER_CHARS // 2)
        for name, parse in PARSERS.items():
            t_big, out_big = _time(parse, big, repeats)
            t_full, out_full = _time(parse, full, repeats)
            t_half, _ = _time(parse, half, repeats)
            rows.append(
                {
                    "family": family,
                    "parser": name,
                    "1MB_ms": t_big * 1e3,
                    "1MB": out_big,
                    "64Ki_ms": t_full * 1e3,
                    "64Ki": out_full,
                    "32Ki_ms": t_half * 1e3,
                    "ratio_64/32": t_full / max(t_half, 1e-9),
                }
            )
    print_table(rows, title=f"parsers on adversarial text (MAX_ANSWER_CHARS = {MAX_ANSWER_CHARS})")
    worst_1mb = max(r["1MB_ms"] for r in rows)
    worst_full = max(r["64Ki_ms"] for r in rows)
    worst_ratio = max(r["ratio_64/32"] for r in rows if r["32Ki_ms"] > 20.0)
    print(
        f"\nworst: 1 MB {worst_1mb:.2f} ms (bound 500 ms), {MAX_ANSWER_CHARS} chars "
        f"{worst_full:.1f} ms, largest 64Ki/32Ki ratio {worst_ratio:.2f} where 32Ki > 20 ms (linear ~2)"
    )
    path = write_result(
        "reliability",
        {
            "max_answer_chars": MAX_ANSWER_CHARS,
            "worst_1mb_ms": worst_1mb,
            "worst_max_answer_ms": worst_full,
            "worst_ratio_64_over_32": worst_ratio,
            "rows": rows,
        },
    )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
