"""How light ``import spotlight.testing`` is, and how fast its factories are.

Run: ``python benchmarks/testing_import.py``. Writes ``benchmarks/results/testing_import.json``.

The import is timed in fresh interpreters (best of 7, so other load on the machine counts
least), beside ``import numpy`` alone — the floor any numpy library pays — and it checks that
torch, open3d, cv2, httpx and the simulator stay unimported. The issue's bound: ≤ 0.3 s.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_result

HEAVY = ("torch", "open3d", "cv2", "httpx", "spotlight.sim", "scipy")
PROBE = (
    "import sys, time; t = time.perf_counter(); import {module}; "
    "dt = time.perf_counter() - t; import json; "
    f"print(json.dumps([dt, [m for m in {HEAVY!r} if m in sys.modules]]))"
)


def import_time(module: str, repeats: int = 7) -> tuple[float, list[str]]:
    """Best wall time of ``import module`` in a fresh interpreter, and the heavy modules it loaded."""
    best, heavy = float("inf"), []
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", PROBE.format(module=module)],
            capture_output=True,
            text=True,
            check=True,
        )
        dt, heavy = json.loads(out.stdout)
        best = min(best, dt)
    return best, heavy


def factory_times() -> list[dict[str, object]]:
    from spotlight.testing import door_frame, plate_points, rgbd_frame

    rows: list[dict[str, object]] = []
    for name, call in [
        ("rgbd_frame ideal 640x480", lambda: rgbd_frame(depth="ideal")),
        ("rgbd_frame spot 640x480", lambda: rgbd_frame(depth="spot")),
        ("door_frame noisy 640x480", lambda: door_frame()),
        ("plate_points 10k", lambda: plate_points(10_000)),
    ]:
        best = float("inf")
        for _ in range(5):
            t = time.perf_counter()
            call()
            best = min(best, time.perf_counter() - t)
        rows.append({"factory": name, "best_ms": round(best * 1e3, 1)})
    return rows


def main() -> None:
    testing_s, heavy = import_time("spotlight.testing")
    numpy_s, _ = import_time("numpy")
    rows = [
        {"import": "numpy", "best_s": round(numpy_s, 3)},
        {"import": "spotlight.testing", "best_s": round(testing_s, 3), "heavy_loaded": heavy},
    ]
    print_table(rows, title="import time (fresh interpreter, best of 7)")
    factories = factory_times()
    print_table(factories, title="factories (best of 5)")
    figures = {
        "import_s": testing_s,
        "numpy_import_s": numpy_s,
        "ratio_to_numpy": testing_s / numpy_s,
        "heavy_modules_loaded": heavy,
        "within_0_3_s": testing_s <= 0.3,
        "factories": factories,
    }
    path = write_result("testing_import", figures)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
