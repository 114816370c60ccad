"""Send :class:`CommandStep` s to Spot and wait on their feedback: the run / back-off loop."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from spotlight.robot.spot._builders import (
    CommandStep,
    build_back_off_commands,
    build_plan_commands,
    build_stop_command,
)
from spotlight.robot.spot._config import SpotConfig
from spotlight.robot.spot._feedback import StepState, read_feedback
from spotlight.robot.spot._plan import PrimitivePlan
from spotlight.robot.spot._sdk import call_sdk

__all__ = ["CommandRunner"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class CommandRunner:
    """Runs commands through a ``RobotCommandClient`` and polls their feedback.

    Attributes:
        config: Feedback period and slack, frames and limits of the back-off.
        command: The ``RobotCommandClient`` (``robot_command``, ``robot_command_feedback``).
        clock: Monotonic clock for deadlines (s).
        sleep: Sleep between feedback polls.
        wall_clock: Local wall clock (s since the epoch) for the commands' ``end_time_secs``.
    """

    config: SpotConfig
    command: Any
    clock: Callable[[], float]
    sleep: Callable[[float], None]
    wall_clock: Callable[[], float]

    def run(
        self, step: CommandStep, deadline: float, *, stop_parts: tuple[str, ...]
    ) -> tuple[StepState, str]:
        """Send one command and poll its feedback until it ends or a deadline passes.

        On the deadline the ``stop_parts`` (``"arm"``, ``"mobility"``) are stopped and the
        state is ``TIMEOUT``.

        Raises:
            RobotError: Any SDK error (its message kept).
        """
        cfg = self.config
        t0 = self.clock()
        step_deadline = min(deadline, t0 + step.duration_s + cfg.feedback_slack_s)
        remaining = max(step_deadline - t0, 0.0)
        if remaining <= 0.0:
            return StepState.TIMEOUT, f"no time left for step {step.name!r}"
        cmd_id = call_sdk(
            f"robot_command ({step.name})",
            self.command.robot_command,
            step.command,
            end_time_secs=self.wall_clock() + remaining,
        )
        while True:
            response = call_sdk(
                f"robot_command_feedback ({step.name})",
                self.command.robot_command_feedback,
                cmd_id,
            )
            state, reason = read_feedback(
                response, step.parts, require_settled=cfg.base_require_settled
            )
            if state is not StepState.IN_PROGRESS:
                return state, reason
            now = self.clock()
            if now >= step_deadline:
                self.stop(stop_parts)
                return StepState.TIMEOUT, (
                    f"step {step.name!r} did not finish within {step_deadline - t0:.1f} s"
                )
            self.sleep(min(cfg.feedback_period_s, max(step_deadline - now, 0.0)))

    def stop(self, parts: tuple[str, ...]) -> None:
        """Stop the arm and/or the base where they are."""
        cmd = build_stop_command(arm="arm" in parts, mobility="mobility" in parts)
        call_sdk("robot_command (stop)", self.command.robot_command, cmd)

    def run_plan(self, plan: PrimitivePlan, deadline: float) -> tuple[StepState, str]:
        """Run a plan's commands in order; back off after a failure in contact.

        Returns:
            ``(DONE, "")``, or the failing step's state and a reason naming the step (and how
            the back-off ended, when the tool had touched the element).
        """
        touched = False
        for step in build_plan_commands(plan, self.config):
            touched = touched or step.contact
            state, reason = self.run(step, deadline, stop_parts=("arm",))
            if state is StepState.STALLED and step.stall_ok:
                logger.debug("step %s stalled against the surface: counted as pressed", step.name)
                state = StepState.DONE
            if state is not StepState.DONE:
                reason = f"{plan.kind.value} step {step.name!r}: {reason}"
                if touched:
                    reason += self.back_off(plan)
                return state, reason
        return StepState.DONE, ""

    def back_off(self, plan: PrimitivePlan) -> str:
        """Best effort after a failure in contact: re-open the claw and retreat.

        Returns:
            A suffix for the failure's reason (``"; backed off"`` or which step ended how).
        """
        slack = self.config.feedback_slack_s
        for step in build_back_off_commands(plan, self.config):
            state, reason = self.run(
                step, self.clock() + step.duration_s + slack, stop_parts=("arm",)
            )
            if state is not StepState.DONE:
                logger.warning("back-off step %s ended %s: %s", step.name, state.value, reason)
                return f"; back-off {step.name!r} ended {state.value}"
        return "; backed off"
