"""A stand-in door/drawer detector that reads the renderer's truth (simulation only).

The packaged detector knows switches only; until a door and handle detector ships (the
doors issue), :meth:`spotlight.Pipeline.open` is given this oracle in simulation. It is a
*detector*: it answers only for the image the robot just captured, with the boxes a perfect
detector would give, so the decisions after it (articulation, grasp, trajectory) are the
library's own.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from spotlight.errors import InvalidInputError
from spotlight.sim._articulation import front_bbox
from spotlight.sim._robot import SimulatedRobot
from spotlight.types import Detection

__all__ = ["OracleArticulatedDetector"]

HANDLE, DOOR, DRAWER = "handle", "door", "drawer"


class OracleArticulatedDetector:
    """``detect(rgb)`` → the true boxes of the handles and fronts in the robot's last capture.

    Labels are ``"handle"``, ``"door"`` and ``"drawer"``, every score 1. A front is reported
    only when its own handle is visible (the front box ignores occlusion).

    Args:
        robot: The simulated robot whose captures are being detected.
    """

    names: ClassVar[list[str]] = [HANDLE, DOOR, DRAWER]

    def __init__(self, robot: SimulatedRobot) -> None:
        self.robot = robot

    def detect(self, rgb: Any, **_: Any) -> list[Detection]:
        """Truth boxes of ``rgb``, which must be the robot's last captured image.

        Raises:
            InvalidInputError: If ``rgb`` is not the last capture (the oracle knows no other).
        """
        last = self.robot.last_render
        if last is None or not np.array_equal(np.asarray(rgb), last.frame.rgb):
            raise InvalidInputError(
                "rgb: the oracle detects only the robot's last captured image", argument="rgb"
            )
        world = self.robot.world
        visible = {t.element_id: t for t in last.truth if t.kind != "switch"}
        out = [Detection(t.bbox, 1.0, 0, HANDLE) for t in visible.values()]
        fronts = [(d.door_id, d.handle_id, 1, DOOR) for d in world.doors]
        fronts += [(d.drawer_id, d.handle_id, 2, DRAWER) for d in world.drawers]
        for front_id, handle_id, class_id, label in fronts:
            if handle_id not in visible:
                continue
            box = front_bbox(world, front_id, self.robot.true_T_world_camera, self.robot.intrinsics)
            if box is not None:
                out.append(Detection(box, 1.0, class_id, label))
        return out
