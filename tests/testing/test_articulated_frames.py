"""door_frame and drawer_frame: their truth is what spotlight.articulated recovers from them."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight.articulated import ArticulationKind, estimate_articulation
from spotlight.errors import InvalidInputError
from spotlight.testing import assert_primitives_equal, door_frame, drawer_frame


@pytest.mark.parametrize(
    ("hinge", "handle", "angle_deg"),
    [("left", "lever", 0), ("right", "bar", 25), ("right", "knob", -15)],
)
def test_a_door_opens_about_its_true_hinge(hinge: str, handle: str, angle_deg: float) -> None:
    frame, truth, leaf, knob = door_frame(hinge=hinge, handle=handle, angle_deg=angle_deg)  # type: ignore[arg-type]
    art = estimate_articulation(frame, leaf, knob)
    assert art.kind is ArticulationKind.DOOR
    # the hinge origins differ along the axis; compare the lines
    off = np.linalg.norm(np.cross(art.origin - truth.origin, truth.axis))
    assert off < 0.01
    assert_primitives_equal(
        [art.primitive], [truth], origin_m=10.0, angle_deg=0.5, check_labels=False
    )
    # a positive turn about the axis swings the handle towards the camera
    lever = art.handle_center - truth.origin
    assert np.cross(truth.axis, lever) @ (frame.T_world_camera.translation - truth.origin) > 0
    assert leaf.x1 < knob.x1 < knob.x2 < leaf.x2 and leaf.y1 < knob.y1 < knob.y2 < leaf.y2


def test_a_drawer_pulls_along_its_normal() -> None:
    frame, truth, front, pull = drawer_frame(angle_deg=-20, depth="spot")
    art = estimate_articulation(frame, front, pull)
    assert art.kind is ArticulationKind.DRAWER
    assert_primitives_equal(
        [art.primitive], [truth], origin_m=0.01, angle_deg=1.0, check_labels=False
    )


def test_same_seed_same_bytes_and_bad_input() -> None:
    a, *_ = door_frame(seed=2)
    b, *_ = door_frame(seed=2)
    assert a.depth.tobytes() == b.depth.tobytes() and a.rgb.tobytes() == b.rgb.tobytes()
    for kwargs, argument in [
        ({"hinge": "top"}, "hinge"),
        ({"handle": "rope"}, "handle"),
        ({"width_m": 0.0}, "width_m"),
        ({"distance_m": -1.0}, "distance_m"),
    ]:
        with pytest.raises(InvalidInputError) as err:
            door_frame(**kwargs)  # type: ignore[arg-type]
        assert err.value.argument == argument
    with pytest.raises(InvalidInputError) as err:
        drawer_frame(sill_m=-0.1)
    assert err.value.argument == "sill_m"
