"""A tiny stand-in world for the exploration logic tests: lamps are bright or dark images."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from spotlight.errors import RobotError
from spotlight.geometry import CameraIntrinsics, Transform, as_transform
from spotlight.robot import InteractionOutcome, OutcomeStatus, SE2Pose
from spotlight.scene_graph import SceneGraph, SceneNode
from spotlight.types import ElementPose, MotionPrimitive, RGBDFrame

K = CameraIntrinsics.from_fov(32, 24, hfov_deg=60)


class ToyWorld:
    """Switch primitives toggle sets of lamps; ``effects[switch][k]`` = lamps of primitive k."""

    def __init__(self, effects: dict[str, list[set[str]]], lamps: Sequence[str]) -> None:
        self.effects = effects
        self.state = dict.fromkeys(lamps, False)
        self.lamp_pos = {lamp: np.array([2.0 * i, 5.0, 2.0]) for i, lamp in enumerate(lamps)}
        self.switch_pos = {s: np.array([2.0 * i, 0.0, 1.1]) for i, s in enumerate(effects)}

    @property
    def wiring(self) -> set[tuple[str, str]]:
        return {(s, lamp) for s, prims in self.effects.items() for eff in prims for lamp in eff}

    def graph(self) -> SceneGraph:
        g = SceneGraph()
        for lamp, p in self.lamp_pos.items():
            g.add_node(SceneNode(lamp, "lamp", p))
        for s, p in self.switch_pos.items():
            pose = ElementPose(p, [0, 1, 0])
            prims = tuple(
                MotionPrimitive("translation", [0, 1, 0], p + np.array([0.01 * k, 0, 0]), f"b{k}")
                for k in range(len(self.effects[s]))
            )
            g.add_node(SceneNode(s, "light switch", p, pose=pose, primitives=prims))
        return g


class ToyRobot:
    def __init__(
        self, world: ToyWorld, *, fail: Sequence[int] = (), crash_at: int | None = None
    ) -> None:
        self.world = world
        self.T = Transform.identity()
        self.executed = 0
        self.fail = set(fail)
        self.crash_at = crash_at

    def capture(self, camera: str) -> RGBDFrame:
        z = self.T.rotation[:, 2]
        eye = self.T.translation
        best = min(
            self.world.lamp_pos,
            key=lambda lamp: (
                -float(
                    (self.world.lamp_pos[lamp] - eye)
                    @ z
                    / np.linalg.norm(self.world.lamp_pos[lamp] - eye)
                )
            ),
        )
        value = 220 if self.world.state[best] else 30
        rgb = np.full((24, 32, 3), value, np.uint8)
        return RGBDFrame(rgb, np.full((24, 32), 20.0, np.float32), K, self.T)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        return InteractionOutcome(OutcomeStatus.SUCCESS)

    def move_camera(self, T_world_camera: Any, *, timeout_s: float = 10.0) -> InteractionOutcome:
        self.T = as_transform(T_world_camera)
        return InteractionOutcome(OutcomeStatus.SUCCESS)

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        n = self.executed
        self.executed += 1
        if self.crash_at is not None and n == self.crash_at:
            raise RobotError("connection lost")
        if n in self.fail:
            return InteractionOutcome(OutcomeStatus.CONTACT_LOST, "slipped")
        s = min(
            self.world.switch_pos,
            key=lambda k: float(np.linalg.norm(self.world.switch_pos[k] - at.center)),
        )
        k = round(float(primitive.origin[0] - self.world.switch_pos[s][0]) / 0.01)
        for lamp in self.world.effects[s][k]:
            self.world.state[lamp] = not self.world.state[lamp]
        return InteractionOutcome(OutcomeStatus.SUCCESS)

    def stow(self) -> InteractionOutcome:
        return InteractionOutcome(OutcomeStatus.SUCCESS)


class ToyVLM:
    """Compares mean brightness; with ``error_rate`` answers a random wrong option."""

    _TEXT: ClassVar[dict[str, str]] = {
        "off_to_on": "The lamp lights up. Verdict: lamp goes from off to on",
        "on_to_off": "It went dark. Verdict: lamp goes from on to off",
        "no_change": "Nothing happened. Verdict: lamp state does not change",
    }

    def __init__(self, error_rate: float = 0.0, seed: int = 0) -> None:
        self.error_rate = error_rate
        self.rng = np.random.default_rng(seed)
        self.calls = 0

    def complete(self, prompt: str, images: Sequence[np.ndarray], *, schema: Any = None) -> str:
        self.calls += 1
        a, b = (float(np.mean(x)) for x in images)
        truth = "off_to_on" if b - a > 50 else "on_to_off" if a - b > 50 else "no_change"
        if self.rng.uniform() < self.error_rate:
            truth = str(self.rng.choice([k for k in self._TEXT if k != truth]))
        return self._TEXT[truth]
