"""Child process of test_journal_crash: the toy exploration, SIGKILLing itself at a given point.

``python _crash_child.py JOURNAL [--press-rel K] [--press-abs N] [--capture-rel K]
[--strategy S]``: explores
the toy world with a journal whose events carry the world's state (lamps, presses, captures),
restoring it first; kills itself with SIGKILL right after the K-th press (or capture) of this
process, or when the world's press count reaches N, before the journal hears of it. Prints the
outcome as JSON when it finishes. Needs ``tests/explore`` on ``PYTHONPATH`` (for ``_toy``).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
from pathlib import Path
from typing import Any

from _toy import ToyRobot, ToyVLM, ToyWorld

from spotlight.explore import Journal, WiringConfig, discover_wiring

LAMPS = ["l0", "l1", "l2", "l3"]
EFFECTS = {"s0": [{"l0"}, {"l1"}], "s1": [{"l0"}], "s2": [{"l2", "l3"}], "s3": [set()]}


class KillingRobot(ToyRobot):
    """A toy robot whose world counts presses and captures, and which dies on cue."""

    def __init__(self, world: ToyWorld, args: argparse.Namespace) -> None:
        super().__init__(world)
        self.args = args
        self.presses = 0  # world history (restored from the journal)
        self.captures = 0
        self.my_presses = 0  # this process only
        self.my_captures = 0

    def execute(self, primitive: Any, *, at: Any, timeout_s: float = 15.0) -> Any:
        out = super().execute(primitive, at=at, timeout_s=timeout_s)  # the lamps toggle here
        self.presses += 1
        self.my_presses += 1
        if self.my_presses == self.args.press_rel or self.presses == self.args.press_abs:
            os.kill(os.getpid(), signal.SIGKILL)  # pressed, not yet journalled
        return out

    def capture(self, camera: str) -> Any:
        frame = super().capture(camera)
        self.captures += 1
        self.my_captures += 1
        if self.my_captures == self.args.capture_rel:
            os.kill(os.getpid(), signal.SIGKILL)
        return frame


def main() -> None:
    """Run (or resume) the exploration and print its outcome."""
    p = argparse.ArgumentParser()
    p.add_argument("journal")
    p.add_argument("--press-rel", type=int, default=-1)
    p.add_argument("--press-abs", type=int, default=-1)
    p.add_argument("--capture-rel", type=int, default=-1)
    p.add_argument("--strategy", default="verify")
    args = p.parse_args()
    logging.basicConfig(level=logging.WARNING)
    world = ToyWorld(EFFECTS, LAMPS)
    robot = KillingRobot(world, args)

    def state() -> dict[str, Any]:
        return {"lamps": dict(world.state), "presses": robot.presses, "captures": robot.captures}

    jr = Journal(Path(args.journal), state=state)
    if (last := jr.last_state) is not None:
        world.state.update(last["lamps"])
        robot.presses, robot.captures = last["presses"], last["captures"]
    cfg = WiringConfig(strategy=args.strategy, margin=2, restore_lamps=True, progress=False)
    report = discover_wiring(robot, world.graph(), ToyVLM(), cfg, journal=jr)  # type: ignore[arg-type]
    print(
        json.dumps(
            {
                "edges": sorted(map(list, report.edges)),
                "presses": robot.presses,
                "lamps": world.state,
                "restored": report.restored,
                "repairs": len(jr.repairs),
            }
        )
    )


if __name__ == "__main__":
    main()
