"""The loopback Spot's body: a :class:`~spotlight.sim.SimulatedRobot` driven by robot commands.

The simulated robot keeps the true and believed states (its error model); the believed world
frame is the robot's ``vision`` frame. Commands run on a clock ``time_scale`` times faster than
the wall clock: a command of duration ``d`` s reports ``IN_PROGRESS`` for ``d / time_scale`` wall
seconds, then its end status; its effect on the world (arm pose, switch state, base pose) is
applied once, when it ends. A newer command for the same part (arm, gripper, mobility)
overrides a running one, which then never takes effect.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from spotlight._typing import Mat4
from spotlight.sim._models import World
from spotlight.sim._render import SensorModel
from spotlight.sim._robot import SimulatedRobot
from spotlight.sim._robot_config import SimulatedRobotConfig
from spotlight.sim._spot_loopback_arm import Contact, ImpedancePlan
from spotlight.sim._spot_loopback_geometry import (
    BODY_HEIGHT_M,
    T_ODOM_VISION,
    T_WR1_COLOR,
    T_WR1_HAND,
    T_WR1_JAW_TIP,
)
from spotlight.sim._spot_loopback_images import HandShot, shoot_hand

__all__ = ["LoopbackRobot", "Part"]


@dataclass
class Part:
    """One part (arm, gripper or mobility) of an accepted command.

    Attributes:
        kind: ``arm_cartesian``, ``arm_impedance``, ``arm_named``, ``arm_stop``, ``gripper``,
            ``mobility`` or ``mobility_stop``.
        duration_s: Robot-time duration (s).
        effect: Applied once at the end; returns the part's end status name.
        running: Status name while in progress.
        end_status: Status name once ended (set by ``effect`` when there is one).
        end_time: Robot-clock end time of the command (mobility only), or None.
        plan: The impedance plan (``arm_impedance``).
        distance: Initial distance to the goal (``arm_cartesian``), m.
        blocked: The base goal is blocked (``mobility``).
        tools: ``(start, desired end, where it stops)`` tool poses in the vision frame
            (``arm_impedance``).
    """

    kind: str
    duration_s: float
    effect: Callable[[], str] | None = None
    running: str = "STATUS_IN_PROGRESS"
    end_status: str = ""
    end_time: float | None = None
    plan: ImpedancePlan | None = None
    distance: float = 0.0
    blocked: bool = False
    tools: tuple[Mat4, Mat4, Mat4] | None = None
    overridden: bool = False
    applied: bool = False


@dataclass
class _Command:
    start: float
    parts: dict[str, Part] = field(default_factory=dict)


class LoopbackRobot:
    """The state behind the loopback's services; every method holds one lock.

    Args:
        world: The simulated world (changes as switches are operated).
        config: The simulated robot's error model.
        seed: Seed of the error model and of the sensor noise.
        sensor: The hand camera's sensor model.
        time_scale: How much faster than the wall clock commands run.
        clock_offset_s: Robot clock minus the local wall clock (s), for time sync.
    """

    def __init__(
        self,
        world: World,
        *,
        config: SimulatedRobotConfig,
        seed: int,
        sensor: SensorModel,
        time_scale: float,
        clock_offset_s: float,
    ) -> None:
        self.sim = SimulatedRobot(world, config, seed=seed, sensor=sensor)
        self.world = world
        self.time_scale = time_scale
        self.clock_offset_s = clock_offset_s
        self.lock = threading.RLock()
        self.powered = False
        self.estopped = False
        self.gripper_open = 0.0  # fraction, 0 closed
        self.grasped = ""
        self.contacts: list[Contact] = []
        self.commands: dict[int, _Command] = {}
        self._active: dict[str, tuple[int, Part]] = {}
        self._ids = itertools.count(1)
        self._rng = np.random.default_rng([seed, 7])
        self._sensor = sensor

    # -- clocks ---------------------------------------------------------------------------------
    def robot_time(self) -> float:
        """The robot's clock: local wall clock plus ``clock_offset_s`` (s since the epoch)."""
        return time.time() + self.clock_offset_s

    def elapsed(self, command_id: int) -> float:
        """Robot-time seconds since a command started (scaled)."""
        return (time.monotonic() - self.commands[command_id].start) * self.time_scale

    # -- poses (believed = vision frame) -------------------------------------------------------
    def T_vision_body(self) -> Mat4:
        """(4, 4) body in the vision frame (standing height ``BODY_HEIGHT_M``)."""
        return self.sim.base_pose.to_transform(BODY_HEIGHT_M).matrix

    def T_vision_odom(self) -> Mat4:
        """(4, 4) odom in the vision frame."""
        return np.linalg.inv(T_ODOM_VISION).astype(np.float64)

    def T_vision_wr1(self) -> Mat4:
        """(4, 4) wrist link in the vision frame, from the arm's reported camera pose."""
        out: Mat4 = self.sim.T_world_camera.matrix @ np.linalg.inv(T_WR1_COLOR)
        return out

    def T_vision_hand(self) -> Mat4:
        """(4, 4) ``hand`` in the vision frame."""
        out: Mat4 = self.T_vision_wr1() @ T_WR1_HAND
        return out

    def true_between_jaws(self, n: int = 5) -> list[np.ndarray]:
        """(3,) true world points from ``hand`` to the jaw tip (what a closing claw holds)."""
        T = self.sim._to_true() @ self.T_vision_wr1()
        a, b = (T @ T_WR1_HAND)[:3, 3], (T @ T_WR1_JAW_TIP)[:3, 3]
        return [a + (b - a) * k / (n - 1) for k in range(n)]

    def move_wr1(self, T_vision_wr1: Mat4) -> bool:
        """Put the wrist at a believed pose (through the simulated arm); False if unreachable."""
        return self.sim.move_camera(T_vision_wr1 @ T_WR1_COLOR, timeout_s=1e6).ok

    def capture(self) -> tuple[HandShot, Mat4]:
        """One hand shot and the colour camera's reported pose in the vision frame."""
        sim = self.sim
        sim.sim_time_s += 0.2
        shot = shoot_hand(
            self.world,
            sim.true_T_world_camera.matrix,
            sim.intrinsics,
            rng=self._rng,
            sensor=self._sensor,
            timestamp=sim.sim_time_s,
        )
        return shot, sim.T_world_camera.matrix

    # -- commands -------------------------------------------------------------------------------
    def accept(self, parts: dict[str, Part]) -> int:
        """Start a command made of ``parts`` (keys ``arm``, ``gripper``, ``mobility``); its id."""
        self.advance()
        cid = next(self._ids)
        self.commands[cid] = _Command(time.monotonic(), parts)
        for key, part in parts.items():
            old = self._active.get(key)
            if old is not None and not old[1].applied:
                old[1].overridden = True
            self._active[key] = (cid, part)
        return cid

    def advance(self) -> None:
        """Apply the effects of every part whose time is up (in command order)."""
        for cid, cmd in self.commands.items():
            for part in cmd.parts.values():
                if part.applied or part.overridden or self.estopped:
                    continue
                if self.elapsed(cid) >= part.duration_s:
                    part.applied = True
                    if part.effect is not None:
                        part.end_status = part.effect()

    def status(self, command_id: int, part: Part) -> tuple[str, str]:
        """``(generic, specific)`` status names of one part now."""
        if self.estopped and not part.applied:
            return "STATUS_ROBOT_FROZEN", part.running
        if part.overridden:
            return "STATUS_COMMAND_OVERRIDDEN", part.running
        if part.end_time is not None and not part.applied and self.robot_time() > part.end_time:
            return "STATUS_COMMAND_TIMED_OUT", part.running
        return "STATUS_PROCESSING", part.end_status if part.applied else part.running

    def estop(self) -> None:
        """Cut motor power: running commands freeze and report ``STATUS_ROBOT_FROZEN``."""
        with self.lock:
            self.advance()
            self.estopped = True
            self.powered = False
