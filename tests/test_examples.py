"""The example scripts run as written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.slow
def test_operate_switch_example_runs() -> None:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "operate_switch.py"), "0"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "s1_push_single: success=" in out.stdout
    assert "timings [s]:" in out.stdout


def test_the_copyable_test_file_passes() -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "-o",
            "addopts=",
            str(EXAMPLES / "test_with_spotlight_testing.py"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "3 passed, 1 xfailed" in out.stdout
