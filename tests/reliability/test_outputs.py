"""Outputs written atomically: modes follow the umask or the file replaced; orphans are cleaned."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from spotlight.scene_graph import SceneGraph, SceneNode
from spotlight.scene_graph._io import atomic_write_text


@pytest.fixture
def umask_027() -> object:
    old = os.umask(0o027)
    yield
    os.umask(old)


@pytest.mark.usefixtures("umask_027")
def test_new_file_mode_follows_the_umask(tmp_path: Path) -> None:
    p = atomic_write_text(tmp_path / "a.json", "{}")
    assert p.stat().st_mode & 0o777 == 0o640
    os.umask(0o002)
    q = atomic_write_text(tmp_path / "b.json", "{}")
    assert q.stat().st_mode & 0o777 == 0o664


@pytest.mark.usefixtures("umask_027")
def test_replaced_file_keeps_its_mode(tmp_path: Path) -> None:
    p = tmp_path / "graph.json"
    p.write_text("old")
    p.chmod(0o604)
    g = SceneGraph()
    g.add_node(SceneNode("lamp_a", "lamp", [0.0, 0.0, 2.0]))
    g.to_json(p)
    assert p.stat().st_mode & 0o777 == 0o604
    assert SceneGraph.from_json(p).node("lamp_a").label == "lamp"


def _dead_pid() -> int:
    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    return int(proc.stdout)


def test_temp_file_of_a_killed_writer_is_cleaned_by_the_next_write(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    # a real orphan: a child starts the atomic write and is SIGKILLed before the rename
    code = (
        "import os, signal, tempfile\n"
        "from spotlight.scene_graph import _io\n"
        "def die(src, dst):\n"
        "    os.kill(os.getpid(), signal.SIGKILL)\n"
        "_io.os.replace = die\n"
        f"_io.atomic_write_text({str(target)!r}, 'x' * 100000)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), check=False)
    assert proc.returncode == -signal.SIGKILL
    orphans = [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert len(orphans) == 1
    assert not target.exists()
    # another live writer's temp file (this process's parent: alive) is left alone
    alive = tmp_path / f".summary.json.{os.getppid()}-abcd.tmp"
    alive.write_text("in flight")
    other = tmp_path / f".other.json.{_dead_pid()}-abcd.tmp"  # another file's: not ours to clean
    other.write_text("")
    atomic_write_text(target, "new")
    assert target.read_text() == "new"
    left = sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp"))
    assert left == sorted([alive.name, other.name])
