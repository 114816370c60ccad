"""Helpers shared by the benchmark scripts: machine info, result files, tables, timing."""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def machine_info() -> dict[str, Any]:
    """CPU, load, Python and library versions: enough to judge whether two runs compare."""
    info: dict[str, Any] = {
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "loadavg_1m": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }
    for mod in ("numpy", "scipy", "cv2", "torch", "open3d", "onnxruntime"):
        m = sys.modules.get(mod)
        if m is not None:
            info[f"{mod}_version"] = getattr(m, "__version__", "?")
    try:
        import torch

        info["torch_threads"] = torch.get_num_threads()
    except ImportError:  # pragma: no cover
        pass
    return info


def write_result(name: str, figures: dict[str, Any]) -> Path:
    """Write ``benchmarks/results/<name>.json`` with the machine info and ``figures``."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    payload = {"benchmark": name, "machine": machine_info(), "figures": figures}
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(payload, indent=2, default=_jsonable) + "\n")
    tmp.replace(path)
    return path


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    return str(value)


def print_table(rows: Sequence[dict[str, Any]], *, title: str | None = None) -> None:
    """Print ``rows`` (dicts with the same keys) as an aligned text table."""
    if title:
        print(f"\n{title}")
    if not rows:
        print("(no rows)")
        return
    keys = list(rows[0])
    cells = [[_fmt(r.get(k)) for k in keys] for r in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    print("  ".join(k.ljust(w) for k, w in zip(keys, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for c in cells:
        print("  ".join(v.ljust(w) for v, w in zip(c, widths, strict=True)))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def time_call(fn: Callable[[], Any], *, repeats: int = 20, warmup: int = 3) -> dict[str, float]:
    """Median / p10 / p90 wall time of ``fn()`` in milliseconds after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    samples.sort()
    return {
        "median_ms": statistics.median(samples),
        "p10_ms": samples[max(0, int(0.1 * len(samples)) - 1)],
        "p90_ms": samples[min(len(samples) - 1, int(0.9 * len(samples)))],
        "n": float(len(samples)),
    }


# -- load guard (same measure as benchmarks/detect.py) ------------------------------------------
def _cpu_busy_s() -> float:
    with open("/proc/stat") as fh:
        parts = fh.readline().split()[1:]
    vals = [int(v) for v in parts]
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0)
    return (sum(vals[:8]) - idle) / os.sysconf("SC_CLK_TCK")


#: Processes whose CPU time counts as ours (a benchmark's own helper subprocess, e.g. the
#: ultralytics baseline worker that detect.py interleaves with its own timings).
HELPER_PIDS: set[int] = set()


def _proc_cpu_s(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _own_cpu_s() -> float:
    t = os.times()
    return t.user + t.system + sum(_proc_cpu_s(pid) for pid in HELPER_PIDS)


class LoadMeter:
    """CPU cores used by *other* processes over an interval (system busy minus ours).

    "Ours" is this process plus the live helpers in :data:`HELPER_PIDS`.

    ``with LoadMeter() as m: ...`` then ``m.others`` (cores). Linux only (``/proc/stat``);
    elsewhere ``m.others`` is ``nan``.
    """

    others: float = float("nan")

    def __enter__(self) -> LoadMeter:
        self._ok = os.path.exists("/proc/stat")
        self.t0 = time.perf_counter()
        self.b0 = _cpu_busy_s() if self._ok else 0.0
        self.o0 = _own_cpu_s()
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._ok:
            return
        dt = max(time.perf_counter() - self.t0, 1e-6)
        self.others = max(0.0, (_cpu_busy_s() - self.b0) - (_own_cpu_s() - self.o0)) / dt


def wait_quiet(max_wait_s: float, quiet: float, *, sample_s: float = 0.5) -> dict[str, float]:
    """Wait until other processes use < ``quiet`` cores (sampled over ``sample_s``).

    Gives up after ``max_wait_s``. Returns ``{"others_cores": last sample, "waited_s": ...,
    "loadavg_1m": ...}`` so a result can say how quiet the machine was.
    """
    t0 = time.perf_counter()
    deadline = t0 + max_wait_s
    while True:
        with LoadMeter() as m:
            time.sleep(sample_s)
        if not m.others >= quiet or time.perf_counter() > deadline:
            return {
                "others_cores": round(m.others, 2),
                "waited_s": round(time.perf_counter() - t0, 1),
                "loadavg_1m": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else -1.0,
            }
