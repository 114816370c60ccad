"""Run one benchmark or all of them: ``python benchmarks/run.py [NAME ...]``.

Each benchmark is a script ``benchmarks/<NAME>.py`` with a ``main(argv)`` that prints a table
and writes ``benchmarks/results/<NAME>.json``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def available() -> list[str]:
    """Names of the benchmark scripts beside this file."""
    return sorted(
        p.stem for p in HERE.glob("*.py") if not p.stem.startswith("_") and p.stem != "run"
    )


def run(name: str, argv: list[str]) -> int:
    """Import ``benchmarks/<name>.py`` and call its ``main(argv)``."""
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / f"{name}.py")
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load benchmark {name!r}")
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(HERE))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(HERE))
    result = module.main(argv)
    return int(result or 0)


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and run the chosen benchmarks."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "names", nargs="*", help=f"benchmarks to run (default: all of {available()})"
    )
    args, rest = parser.parse_known_args(argv)
    names = args.names or available()
    unknown = sorted(set(names) - set(available()))
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; choose from {available()}")
    status = 0
    for name in names:
        t0 = time.perf_counter()
        print(f"=== {name} ===", flush=True)
        status |= run(name, rest)
        print(f"=== {name}: {time.perf_counter() - t0:.1f} s ===", flush=True)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
