"""Every reader of outside files and text, under the kernel's memory cap: typed errors, bounded.

Mutated copies of real files (a scene graph, a wiring journal, a cache record, a Pipeline config)
and of real VLM answers are read in one child process whose address space is capped with
``RLIMIT_AS`` at its size after the imports plus 512 MiB, so an allocation beyond the bound
fails in the kernel rather than being trusted to the code. Per case the child reports the
outcome (``ok``, ``refused`` with a ``SpotlightError``, ``escaped`` with anything else, or
``memory``), the CPU and wall time and the peak resident memory above the level before it.

Bounds asserted per case: ``ok`` or ``refused``; CPU ≤ 1 s (wall ≤ 3 s: the machines are shared);
peak ≤ 512 MiB. The checkpoint readers have their own suite (``test_checkpoint_fuzz.py``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import spotlight
from spotlight import sim
from spotlight.affordance import CachedVLMClient
from spotlight.explore import WiringConfig, discover_wiring
from spotlight.pipeline import PipelineConfig
from spotlight.testing import ScriptedVLM

CAP_MB = 512
MAX_CPU_S = 1.0
MAX_WALL_S = 3.0
MUTATIONS_PER_FILE = 14
PROMPT = "which switch?"
IMAGE = np.zeros((4, 4, 3), np.uint8)

_CHILD = r"""
import json, os, re, resource, sys, time
from pathlib import Path

def vm_bytes():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")

def status_kib(field):
    with open("/proc/self/status") as fh:
        m = re.search(field + r":\s+(\d+)", fh.read())
    return int(m.group(1)) if m else 0

import numpy as np
from spotlight import SceneGraph
from spotlight.affordance import CachedVLMClient, parse_affordance, parse_state_change
from spotlight.errors import SpotlightError
from spotlight.explore import Journal
from spotlight.pipeline import PipelineConfig

PROMPT, IMAGE = sys.argv[3], np.zeros((4, 4, 3), np.uint8)

def read(kind, path):
    if kind == "graph":
        SceneGraph.from_json(path)
    elif kind == "journal":
        Journal(Path(path)).resume()
    elif kind == "config":
        PipelineConfig.from_file(path)
    elif kind == "cache":
        folder = Path(path).parent.parent
        CachedVLMClient(None, folder, mode="replay", model="m").lookup(PROMPT, [IMAGE])
    elif kind == "affordance":
        parse_affordance(Path(path).read_bytes().decode("utf-8", "replace"))
    elif kind == "state":
        parse_state_change(Path(path).read_bytes().decode("utf-8", "replace"))

cases = json.loads(open(sys.argv[1]).read())
cap = vm_bytes() + int(sys.argv[2]) * 2**20
resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
for kind, path in cases:
    print("START " + path, flush=True)
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass
    base = status_kib("VmRSS")
    t0, c0 = time.perf_counter(), time.process_time()
    outcome, err = "ok", None
    try:
        read(kind, path)
    except MemoryError:
        outcome, err = "memory", "MemoryError"
    except SpotlightError as exc:
        outcome, err = "refused", type(exc).__name__
    except BaseException as exc:
        outcome, err = "escaped", f"{type(exc).__name__}: {str(exc)[:200]}"
    print("RESULT " + json.dumps({"kind": kind, "path": path, "outcome": outcome, "error": err,
          "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
          "peak_mb": max(status_kib("VmHWM") - base, 0) / 1024}), flush=True)
"""


def _mutants(data: bytes, rng: random.Random) -> list[bytes]:
    """Seeded hostile variants of one real file: torn, flipped, nested, inflated, re-encoded."""
    out = [
        data,
        data[: len(data) // 2],
        data[:-1],
        b"",
        b"\xff\xfe" + data.decode().encode("utf-16-le"),
    ]
    for _ in range(MUTATIONS_PER_FILE - len(out)):
        b = bytearray(data)
        op = rng.randrange(6)
        at = rng.randrange(max(len(b), 1))
        if op == 0:  # flipped bytes
            for _ in range(rng.randint(1, 8)):
                b[rng.randrange(len(b))] = rng.randrange(256)
        elif op == 1:  # deep nesting
            depth = rng.choice([1000, 50_000, 200_000])
            b[at:at] = b"[" * depth + b"]" * depth
        elif op == 2:  # an enormous number
            b[at:at] = b"9" * rng.choice([5000, 100_000])
        elif op == 3:  # a chunk repeated to about a megabyte
            chunk = bytes(b[at : at + 64]) or b"x"
            b[at:at] = chunk * (2**20 // len(chunk))
        elif op == 4:  # invalid UTF-8
            b[at:at] = b"\xc3\x28\xa0\xa1\xff"
        else:  # a line of garbage in the middle
            b[at:at] = b"\n{garbage\n"
        out.append(bytes(b))
    return out


def _toy_module() -> Any:
    """``tests/explore/_toy.py`` (the toy world of the wiring tests), loaded from its file."""
    path = Path(__file__).resolve().parents[1] / "explore" / "_toy.py"
    spec = importlib.util.spec_from_file_location("_toy", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _originals(root: Path) -> tuple[dict[str, bytes], Path]:
    """One real file per reader, made by the library itself."""
    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0)
    graph.to_json(root / "graph.json")
    (root / "config.json").write_text(PipelineConfig().model_dump_json())
    toy = _toy_module()
    world = toy.ToyWorld({"s0": [{"l0"}, {"l1"}], "s1": [{"l0"}]}, ["l0", "l1"])
    journal = root / "journal.jsonl"
    config = WiringConfig(progress=False)
    discover_wiring(toy.ToyRobot(world), world.graph(), toy.ToyVLM(), config, journal=journal)

    answer = ScriptedVLM(['{"switch_type": "push_button", "button_count": 1}'], model="m")
    cache = CachedVLMClient(answer, root / "cache", mode="record", model="m")
    cache.complete(PROMPT, [IMAGE])
    (record,) = (root / "cache").rglob("*.json")
    return {
        "graph": (root / "graph.json").read_bytes(),
        "config": (root / "config.json").read_bytes(),
        "journal": journal.read_bytes(),
        "cache": record.read_bytes(),
        "affordance": b"A push button, two of them side by side; symbols: none. "
        b'```json\n{"switch_type": "push_button", "button_count": 2, "arrangement": "horizontal"}\n```',
        "state": b"Comparing the two images: the lamp was off and is now on.\nAnswer: changed",
    }, record


def _run(cases: list[tuple[str, str]], tmp: Path) -> list[dict[str, Any]]:
    env = dict(os.environ)
    src = str(Path(spotlight.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    listing = tmp / "cases.json"
    listing.write_text(json.dumps(cases))
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(listing), str(CAP_MB), PROMPT],
        capture_output=True, text=True, timeout=600, env=env, check=False,
    )  # fmt: skip
    results = [
        json.loads(line[7:]) for line in proc.stdout.splitlines() if line.startswith("RESULT ")
    ]
    assert len(results) == len(cases), f"the child stopped early:\n{proc.stderr[-3000:]}"
    return results


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    root = tmp_path_factory.mktemp("readers")
    originals, record = _originals(root)
    rng = random.Random(0)  # seeded: the same mutants on every run
    cases: list[tuple[str, str]] = []
    for kind, data in originals.items():
        for i, mutant in enumerate(_mutants(data, rng)):
            if kind == "cache":  # the cache reads the record at its own key's path
                folder = root / f"cache-{i}"
                path = folder / record.parent.name / record.name
            else:
                path = root / kind / f"{i:02d}"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(mutant)
            cases.append((kind, str(path)))
    return _run(cases, root)


def test_every_reader_case_is_typed_and_bounded(results: list[dict[str, Any]]) -> None:
    bad = [
        r
        for r in results
        if r["outcome"] not in ("ok", "refused")
        or r["cpu_s"] > MAX_CPU_S
        or r["wall_s"] > MAX_WALL_S
        or r["peak_mb"] > CAP_MB
    ]
    assert not bad, "\n".join(json.dumps(r) for r in bad)


def test_the_suite_exercises_every_reader_and_both_outcomes(results: list[dict[str, Any]]) -> None:
    kinds = {r["kind"] for r in results}
    assert kinds == {"graph", "config", "journal", "cache", "affordance", "state"}
    for kind in ("graph", "journal", "config"):
        outcomes = {r["outcome"] for r in results if r["kind"] == kind}
        assert outcomes == {"ok", "refused"}, (kind, outcomes)  # the original loads, mutants fail
    # a bad cache record is a miss, never an error
    assert {r["outcome"] for r in results if r["kind"] == "cache"} == {"ok"}
