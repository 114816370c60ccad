"""Send :class:`CommandStep` s to Spot and wait on their feedback: the run / check / back-off loop.

Each step is bounded by its own budget (its nominal duration plus ``feedback_slack_s``); a step
that stalls, is cancelled or runs out of time is stopped where it is. A plan that fails after
the tool touched the element backs off (claw open, retreat) and stows; an SDK error mid-plan
stops and stows the arm (best effort) before it propagates.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from spotlight.errors import RobotError, RobotFailure
from spotlight.robot.spot._builders import (
    CommandStep,
    build_back_off_commands,
    build_plan_commands,
    build_stop_command,
    build_stow_command,
)
from spotlight.robot.spot._config import SpotConfig
from spotlight.robot.spot._feedback import StepState, read_contact, read_feedback
from spotlight.robot.spot._plan import PrimitivePlan
from spotlight.robot.spot._sdk import call_sdk

__all__ = ["CommandRunner", "StepResult"]

logger = logging.getLogger(__name__)

_STOP_ON = (StepState.STALLED, StepState.CANCELLED)


@dataclass(frozen=True)
class StepResult:
    """How one command ended and what contact its feedback showed.

    Attributes:
        state: The final :class:`StepState`.
        reason: Why, for every state but ``DONE``.
        resisted_ever: Resistance was met at some feedback poll (impedance steps).
        resisted_last: Resistance was met at the last poll.
        max_force_n: Largest measured force along tool x (N; NaN without impedance feedback).
        holding: The claw closed on something at the last poll (``None``: no gripper feedback).
    """

    state: StepState
    reason: str = ""
    resisted_ever: bool = False
    resisted_last: bool = False
    max_force_n: float = math.nan
    holding: bool | None = None


def step_budget_s(step: CommandStep, config: SpotConfig) -> float:
    """A step's time budget: its nominal duration plus ``feedback_slack_s`` (s)."""
    return step.duration_s + config.feedback_slack_s


@dataclass(frozen=True)
class CommandRunner:
    """Runs commands through a ``RobotCommandClient`` and polls their feedback.

    Attributes:
        config: Feedback period and slack, frames and limits of the back-off.
        command: The ``RobotCommandClient`` (``robot_command``, ``robot_command_feedback``).
        state: The ``RobotStateClient`` (``get_robot_state``), asked whether the claw still holds.
        clock: Monotonic clock for deadlines (s).
        sleep: Sleep between feedback polls.
        wall_clock: Local wall clock (s since the epoch) for mobility ``end_time_secs``.
    """

    config: SpotConfig
    command: Any
    state: Any
    clock: Callable[[], float]
    sleep: Callable[[float], None]
    wall_clock: Callable[[], float]

    def run(self, step: CommandStep, deadline: float, *, stop_parts: tuple[str, ...]) -> StepResult:
        """Send one command and poll its feedback until it ends or its budget runs out.

        A step that stalls (unless ``stall_ok``), is cancelled or runs past
        ``min(deadline, now + step budget)`` gets a stop command for ``stop_parts`` (``"arm"``,
        ``"mobility"``). Only mobility commands carry an ``end_time_secs``: the robot applies
        end times to mobility and velocity commands only.

        Raises:
            RobotError: Any SDK error; ``ESTOPPED`` for a robot that reports itself frozen.
        """
        cfg = self.config
        t0 = self.clock()
        step_deadline = min(deadline, t0 + step_budget_s(step, cfg))
        remaining = max(step_deadline - t0, 0.0)
        if remaining <= 0.0:
            return StepResult(StepState.TIMEOUT, f"no time left for step {step.name!r}")
        end = {"end_time_secs": self.wall_clock() + remaining} if "mobility" in step.parts else {}
        cmd_id = call_sdk(
            f"robot_command ({step.name})", self.command.robot_command, step.command, **end
        )
        ever, last, fmax, holding = False, False, math.nan, None
        while True:
            response = call_sdk(
                f"robot_command_feedback ({step.name})",
                self.command.robot_command_feedback,
                cmd_id,
            )
            contact = read_contact(response)
            last = contact.resisted(cfg.contact_force_n, cfg.contact_tracking_m)
            ever = ever or last
            if not math.isnan(contact.force_n) and not contact.force_n <= fmax:
                fmax = contact.force_n
            holding = contact.holding if contact.holding is not None else holding
            state, reason = read_feedback(
                response, step.parts, require_settled=cfg.base_require_settled
            )
            if state is StepState.FROZEN:
                raise RobotError(f"step {step.name!r}: {reason}", failure=RobotFailure.ESTOPPED)
            if state is not StepState.IN_PROGRESS:
                if state in _STOP_ON and not (state is StepState.STALLED and step.stall_ok):
                    self.stop(stop_parts)
                return StepResult(state, reason, ever, last, fmax, holding)
            now = self.clock()
            if now >= step_deadline:
                self.stop(stop_parts)
                why = f"step {step.name!r} did not finish within {step_deadline - t0:.1f} s"
                return StepResult(StepState.TIMEOUT, why, ever, last, fmax, holding)
            self.sleep(min(cfg.feedback_period_s, max(step_deadline - now, 0.0)))

    def stop(self, parts: tuple[str, ...]) -> None:
        """Stop the arm and/or the base where they are."""
        cmd = build_stop_command(arm="arm" in parts, mobility="mobility" in parts)
        call_sdk("robot_command (stop)", self.command.robot_command, cmd)

    def _checked(self, step: CommandStep, result: StepResult) -> tuple[StepState, str]:
        """A finished step's state after its contact check (``NO_EFFECT``, ``CONTACT_LOST``)."""
        state = (
            StepState.DONE if result.state is StepState.STALLED and step.stall_ok else result.state
        )
        if state is not StepState.DONE:
            return state, result.reason
        force = f"max measured force {result.max_force_n:.1f} N"
        if step.check in ("press", "turn") and not result.resisted_ever:
            return StepState.NO_EFFECT, f"met no resistance ({force})"
        if step.check == "turn" and not result.resisted_last:
            return StepState.CONTACT_LOST, f"slipped off the knob during the turn ({force})"
        if step.check == "grasp" and result.holding is False:
            return StepState.CONTACT_LOST, "the claw closed on nothing: the handle was missed"
        if step.check == "hold" and self._holding() is False:
            return StepState.CONTACT_LOST, "the claw lost the handle during the pull"
        return StepState.DONE, ""

    def _holding(self) -> bool | None:
        """``manipulator_state.is_gripper_holding_item`` now (``None`` if the state lacks it)."""
        state = call_sdk("get_robot_state", self.state.get_robot_state)
        if not state.HasField("manipulator_state"):
            return None
        return bool(state.manipulator_state.is_gripper_holding_item)

    def run_plan(self, plan: PrimitivePlan, deadline: float) -> tuple[StepState, str]:
        """Run a plan's commands in order; back off and stow after a failure in contact.

        Returns:
            ``(DONE, "")``, or the failing step's state and a reason naming the step (and how
            the back-off ended, when the tool had touched the element).

        Raises:
            RobotError: An SDK error (after a best-effort stop and stow).
        """
        touched = False
        try:
            for step in build_plan_commands(plan, self.config):
                touched = touched or step.contact
                result = self.run(step, deadline, stop_parts=("arm",))
                state, reason = self._checked(step, result)
                if state is not StepState.DONE:
                    reason = f"{plan.kind.value} step {step.name!r}: {reason}"
                    if touched:
                        reason += self.back_off(plan)
                    return state, reason + self.stow_after_failure()
        except RobotError:
            self.stop_and_stow()
            raise
        return StepState.DONE, ""

    def back_off(self, plan: PrimitivePlan) -> str:
        """Best effort after a failure in contact: re-open the claw and retreat.

        Returns:
            A suffix for the failure's reason (``"; backed off"`` or which step ended how).
        """
        for step in build_back_off_commands(plan, self.config):
            result = self.run(
                step, self.clock() + step_budget_s(step, self.config), stop_parts=("arm",)
            )
            if result.state is not StepState.DONE:
                logger.warning(
                    "back-off step %s ended %s: %s", step.name, result.state.value, result.reason
                )
                return f"; back-off {step.name!r} ended {result.state.value}"
        return "; backed off"

    def stow_step(self) -> CommandStep:
        """The stow command: claw closed, arm stowed, budget ``stow_timeout_s``."""
        return CommandStep(
            "stow", build_stow_command(), ("arm_named", "gripper"), self.config.stow_timeout_s
        )

    def stow_after_failure(self) -> str:
        """Stow after a failed primitive; the suffix says how it ended."""
        step = self.stow_step()
        result = self.run(step, self.clock() + step.duration_s, stop_parts=("arm",))
        return (
            "; stowed" if result.state is StepState.DONE else f"; stow ended {result.state.value}"
        )

    def stop_and_stow(self) -> None:
        """Best effort after an SDK error: stop the arm and the base, then stow; errors logged."""
        for what, action in (
            ("stop", lambda: self.stop(("arm", "mobility"))),
            ("stow", self.stow_after_failure),
        ):
            try:
                action()
            except RobotError as exc:  # the robot may be unreachable or frozen
                logger.warning("%s after an error failed: %s", what, exc)
