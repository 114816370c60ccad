"""Kill-and-resume benchmark of ``spotlight demo``: SIGKILLs at random points, then compare.

1. An uninterrupted reference: ``spotlight demo --out REF --fresh``.
2. The same demo in another folder, SIGKILLed ``--kills`` times at seeded random points and
   resumed after each kill (``spotlight demo --out RUN``, no ``--fresh``). A kill point is "after
   the run has written n more records (journal lines + switches checkpointed), n uniform in
   [0, records / kills], then a uniform 0-0.6 s delay", so the kills spread over the whole
   run: start-up, the switch phase, the wiring phase, the door and the outputs.
3. With probability ``--tear`` after a kill, a torn line (a random prefix of a real event, or
   zero bytes) is appended to the journal, as a crash in the middle of a write would leave it (a
   SIGKILL alone cannot cut one ``write`` of a small line).
4. After the last kill the run resumes to completion. Checks: the wiring (and the other summary
   figures) against the reference; journal interactions unique per (switch, primitive, cycle)
   with ids op-0000.. in order, restores unique; the interaction sequence and the final world
   every injected tear repaired. Reported, not promised: whether the interaction sequence, final
   world, door and lamp beliefs equal the reference's (a resume looks at the lamps again, which
   draws other sensor noise). That no press is executed twice in the world rests on the world
   snapshot riding in the same journal line as the event (the deterministic test counts presses).

Run: ``python benchmarks/reliability_journal.py [--kills 5] [--seed 0] [--tear 0.2]
[--reference DIR]`` (``--kills 50`` for the issue's number; about 10 s per kill on 2 cores).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_result


def _demo_cmd(out: Path, seed: int, *, fresh: bool) -> list[str]:
    cmd = [sys.executable, "-m", "spotlight.cli", "demo", "--out", str(out), "--quiet"]
    cmd += ["--seed", str(seed)]
    return [*cmd, "--fresh"] if fresh else cmd


def _progress(out: Path) -> int:
    """Records written so far: journal lines plus switches checkpointed by the first phase."""
    n = 0
    with contextlib.suppress(OSError):
        n += (out / "journal.jsonl").read_bytes().count(b"\n")
    with contextlib.suppress(OSError, ValueError, KeyError):
        n += len(json.loads((out / "demo_state.json").read_text())["operated"])
    return n


def _events(out: Path) -> list[dict[str, Any]]:
    return [json.loads(x) for x in (out / "journal.jsonl").read_text().splitlines() if x.strip()]


def _interactions(events: list[dict[str, Any]]) -> list[tuple[str, int, int, str]]:
    return [
        (e["switch"], e["primitive"], e["cycle"], e["status"])
        for e in events
        if e["type"] == "interaction"
    ]


def _final_world(events: list[dict[str, Any]]) -> dict[str, Any]:
    states = [e["state"]["world"] for e in events if "state" in e]
    return states[-1] if states else {}


def _tear(out: Path, rng: np.random.Generator) -> str:
    """Append a torn line to the journal: a random prefix of its last event, or zero bytes."""
    path = out / "journal.jsonl"
    if not path.exists() or not path.read_bytes().strip():
        return "none (no journal yet)"
    last = path.read_bytes().rstrip(b"\n").rsplit(b"\n", 1)[-1]
    if rng.random() < 0.25:
        tail = b"\x00" * int(rng.integers(1, 64))
        kind = "zeros"
    else:
        tail = last[: int(rng.integers(1, len(last)))]
        kind = "prefix"
    with path.open("ab") as fh:
        fh.write(tail)
    return kind


def _reference(ref: Path, seed: int) -> tuple[dict[str, Any], float]:
    if (ref / "summary.json").exists() and (ref / "journal.jsonl").exists():
        return json.loads((ref / "summary.json").read_text()), float("nan")
    t0 = time.perf_counter()
    subprocess.run(_demo_cmd(ref, seed, fresh=True), check=True, stdout=subprocess.DEVNULL)
    return json.loads((ref / "summary.json").read_text()), time.perf_counter() - t0


def run(args: argparse.Namespace) -> dict[str, Any]:
    rng = np.random.default_rng(args.seed)
    work = Path(args.work or tempfile.mkdtemp(prefix="spotlight-kills-"))
    ref = Path(args.reference) if args.reference else work / "reference"
    summary_ref, ref_s = _reference(ref, args.demo_seed)
    events_ref = _events(ref)
    total = _progress(ref)
    out = work / "killed"
    kills: list[dict[str, Any]] = []
    tears: list[str] = []
    t_all = time.perf_counter()
    fresh = True
    for i in range(args.kills):
        target = int(rng.integers(0, max(1, total // max(args.kills, 1)) + 1))
        delay = float(rng.uniform(0.0, 0.6))
        start_progress = 0 if fresh else _progress(out)
        proc = subprocess.Popen(
            _demo_cmd(out, args.demo_seed, fresh=fresh),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        fresh = False
        t0 = time.perf_counter()
        while proc.poll() is None and _progress(out) - start_progress < target:
            time.sleep(0.02)
        time.sleep(delay)
        if proc.poll() is not None:
            kills.append({"kill": i, "delivered": False, "rc": proc.returncode})
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        row = {
            "kill": i,
            "delivered": True,
            "after_s": round(time.perf_counter() - t0, 2),
            "progress": _progress(out),
        }
        if rng.random() < args.tear:
            row["tear"] = _tear(out, rng)
            tears.append(row["tear"])
        kills.append(row)
        print(
            f"kill {i + 1}/{args.kills}: {row['after_s']} s after start, "
            f"{row['progress']}/{total} records{', tear ' + row['tear'] if 'tear' in row else ''}",
            flush=True,
        )
    t0 = time.perf_counter()
    subprocess.run(
        _demo_cmd(out, args.demo_seed, fresh=False), check=True, stdout=subprocess.DEVNULL
    )
    final_s = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    events = _events(out)
    inter = _interactions(events)
    ids = [e["id"] for e in events if e["type"] == "interaction"]
    restores = [
        (e["switch"], e["primitive"], e["status"]) for e in events if e["type"] == "restore"
    ]
    keys = [(s, j, c) for s, j, c, _ in inter]
    repairs = [e for e in events if e["type"] == "repair"]
    injected = sum(t in ("zeros", "prefix") for t in tears)
    truth = _final_world(events).get("lamps", {})
    belief = summary["lamp_states"]
    checks = {
        "wiring_equal": summary["wiring_found"] == summary_ref["wiring_found"],
        "interactions_unique": len(set(keys)) == len(keys),
        "interaction_ids_in_order": ids == [f"op-{k:04d}" for k in range(len(ids))],
        "restores_unique": len(set(restores)) == len(restores),
        "switch_phase_equal": [
            (r["switch"], r["success"], r["affordance"]) for r in summary["operations"]
        ]
        == [(r["switch"], r["success"], r["affordance"]) for r in summary_ref["operations"]],
        "door_opened": summary["door"]["opened"] == summary_ref["door"]["opened"],
        "torn_tails_repaired": injected == 0 or len(repairs) >= 1,  # and every line parses
    }
    # not promised: after a resume the lamps are looked at again (their images died with the
    # process), which draws other sensor noise, so later steps may differ from the reference
    same = {
        "interaction_sequence_equal": inter == _interactions(events_ref),
        "final_world_equal": _final_world(events) == _final_world(events_ref),
        "door_equal": summary["door"] == summary_ref["door"],
        # not a proof of "no press twice": the uninterrupted run's belief can be off too
        "lamps_as_journal_believes": {k: v == "on" for k, v in belief.items()} == truth,
        "reference_lamps_as_believed": {k: v == "on" for k, v in summary_ref["lamp_states"].items()}
        == _final_world(events_ref).get("lamps", {}),
    }
    figures = {
        "kills_asked": args.kills,
        "kills_delivered": sum(k["delivered"] for k in kills),
        "torn_tails_injected": injected,
        "journal_repair_events": len(repairs),
        "records_in_reference": total,
        "checks": checks,
        "all_ok": all(checks.values()),
        "identical_to_reference": same,
        "door": {"reference": summary_ref["door"], "killed_and_resumed": summary["door"]},
        "wiring": summary["wiring_found"],
        "reference": {
            k: summary_ref[k]
            for k in ("wiring_scores", "switches_operated", "robot_actions", "vlm_calls")
        }
        | {"interactions": len(_interactions(events_ref)), "seconds": round(ref_s, 1)},
        "killed_and_resumed": {
            k: summary[k]
            for k in ("wiring_scores", "switches_operated", "robot_actions", "vlm_calls")
        }
        | {"interactions": len(inter)},
        "wall_s_kill_loop": round(time.perf_counter() - t_all, 1),
        "wall_s_final_resume": round(final_s, 1),
        "kills": kills,
        "seed": args.seed,
        "demo_seed": args.demo_seed,
        "tear_probability": args.tear,
        "command": "python benchmarks/reliability_journal.py " + " ".join(args.argv),
    }
    return figures


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run the kill loop, print the checks and write the result file."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kills", type=int, default=5, help="SIGKILLs to deliver (issue: 50)")
    p.add_argument("--seed", type=int, default=0, help="seed of the kill points and tears")
    p.add_argument("--demo-seed", type=int, default=0, help="the demo's world seed")
    p.add_argument("--tear", type=float, default=0.2, help="probability of a torn tail per kill")
    p.add_argument("--reference", default=None, help="reuse an uninterrupted demo folder")
    p.add_argument("--work", default=None, help="working folder (default: a temp folder)")
    p.add_argument("--no-write", action="store_true", help="do not write the result file")
    args = p.parse_args(argv)
    args.argv = list(argv if argv is not None else sys.argv[1:])
    os.environ.setdefault("PYTHONHASHSEED", "0")
    figures = run(args)
    print_table(
        [
            {"check": k, "ok": v}
            for k, v in {**figures["checks"], **figures["identical_to_reference"]}.items()
        ],
        title=f"{figures['kills_delivered']} SIGKILLs, {figures['torn_tails_injected']} torn tails",
    )
    print_table(
        [
            {"run": "uninterrupted", **figures["reference"]},
            {"run": "killed + resumed", **figures["killed_and_resumed"]},
        ]
    )
    if not args.no_write:
        print("wrote", write_result("reliability_journal", figures))
    return 0 if figures["all_ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
