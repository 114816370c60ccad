from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, look_at
from spotlight.types import BBox, Detection, ElementPose, MotionPrimitive, MotionType, RGBDFrame

coords = st.floats(-1e4, 1e4, allow_nan=False)
sizes = st.floats(0.5, 1e3)


@st.composite
def boxes(draw: st.DrawFn) -> BBox:
    x, y, w, h = draw(coords), draw(coords), draw(sizes), draw(sizes)
    return BBox(x, y, x + w, y + h)


@given(b=boxes())
def test_box_conversions_roundtrip(b: BBox) -> None:
    for back in (BBox.from_xyxy(b.xyxy()), BBox.from_xywh(b.xywh()), BBox.from_cxcywh(b.cxcywh())):
        np.testing.assert_allclose(back.xyxy(), b.xyxy(), rtol=1e-9, atol=1e-6)


@given(b=boxes())
def test_yolo_roundtrip(b: BBox) -> None:
    back = BBox.from_yolo(b.yolo(1920, 1080), 1920, 1080)
    np.testing.assert_allclose(back.xyxy(), b.xyxy(), rtol=1e-9, atol=1e-6)


@given(a=boxes(), b=boxes())
def test_iou_is_symmetric_and_bounded(a: BBox, b: BBox) -> None:
    assert a.iou(b) == pytest.approx(b.iou(a))
    assert 0.0 <= a.iou(b) <= 1.0
    assert a.iou(a) == pytest.approx(1.0)


def test_box_geometry() -> None:
    b = BBox(10, 20, 30, 60)
    assert (b.width, b.height, b.area, b.center) == (20, 40, 800, (20, 40))
    assert b.iou(BBox(20, 20, 40, 60)) == pytest.approx(1 / 3)
    assert b.iou(BBox(100, 100, 110, 110)) == 0.0
    assert b.intersection_area(BBox(20, 20, 40, 60)) == 400
    assert b.contains_point(10, 60) and not b.contains_point(9.9, 30)
    assert b.clip(25, 50) == BBox(10, 20, 25, 50)
    assert b.expand(2.0) == BBox(0, 0, 40, 80)
    assert b.expand(margin=5) == BBox(5, 15, 35, 65)
    assert str(b) == "BBox(10.0, 20.0, 30.0, 60.0)"


@pytest.mark.parametrize(
    ("xyxy", "argument"),
    [
        ((0, 0, 0, 10), "bbox"),
        ((5, 0, 1, 10), "bbox"),
        ((0, 0, 10, float("nan")), "bbox.y2"),
        ((0, float("inf"), 10, 10), "bbox.y1"),
    ],
    ids=["zero-width", "inverted", "nan", "inf"],
)
def test_bad_boxes_are_rejected(xyxy, argument) -> None:
    with pytest.raises(InvalidInputError) as err:
        BBox(*xyxy)
    assert err.value.argument == argument


def test_box_operations_reject_impossible_results() -> None:
    with pytest.raises(InvalidInputError) as err:
        BBox(700, 10, 800, 20).clip(640, 480)
    assert err.value.argument == "bbox"  # the clipped box would not overlap the image
    with pytest.raises(InvalidInputError) as err:
        BBox(0, 0, 10, 10).expand(-1.0)
    assert err.value.argument == "factor"
    with pytest.raises(InvalidInputError) as err:
        BBox.from_xyxy([1, 2, 3])
    assert err.value.argument == "xyxy"


def test_detection_validates_fields() -> None:
    d = Detection(BBox(0, 0, 1, 1), 0.5, 2, "switch")
    assert d.class_id == 2
    with pytest.raises(InvalidInputError) as err:
        Detection(BBox(0, 0, 1, 1), 1.5)
    assert err.value.argument == "score"
    with pytest.raises(InvalidInputError) as err:
        Detection(BBox(0, 0, 1, 1), 0.5, -1)
    assert err.value.argument == "class_id"
    with pytest.raises(InvalidInputError) as err:
        Detection((0, 0, 1, 1), 0.5)  # type: ignore[arg-type]
    assert err.value.argument == "bbox"


def _frame(depth: np.ndarray, **kwargs) -> RGBDFrame:
    h, w = depth.shape
    cam = CameraIntrinsics(100.0, 100.0, (w - 1) / 2, (h - 1) / 2, w, h)
    return RGBDFrame(
        np.zeros((h, w, 3), np.uint8), depth, cam, look_at([0, 0, 0], [1, 0, 0]), **kwargs
    )


def test_frame_points_are_in_world_frame_with_validity() -> None:
    depth = np.full((5, 7), 2.0, np.float32)
    depth[0, 0] = 0.0
    depth[1, 1] = np.nan
    depth[2, 2] = np.inf
    frame = _frame(depth)
    pts = frame.points()
    assert pts.points_world.shape == (32, 3)
    assert pts.valid.sum() == 32 and not pts.valid[1, 1]
    # camera looks along +x: every point is 2 m ahead
    np.testing.assert_allclose(pts.points_world[:, 0], 2.0)
    centre = pts.points_world[np.all(pts.uv == [3, 2], axis=1)][0]
    np.testing.assert_allclose(centre, [2.0, 0.0, 0.0], atol=1e-12)
    inside = frame.points(bbox=BBox(2, 1, 4, 3))
    assert len(inside.uv) == 9 - 1  # (2, 2) is inf
    assert inside.valid.shape == (3, 3)
    assert np.all((inside.uv >= [2, 1]) & (inside.uv <= [4, 3]))
    assert frame.points(stride=2).points_world.shape[0] == 12 - 2  # (0, 0) is 0, (2, 2) is inf


def test_frame_accepts_uint16_millimetres_with_explicit_scale() -> None:
    depth_mm = np.full((4, 4), 1500, np.uint16)
    frame = _frame(depth_mm, depth_scale=0.001)
    assert frame.depth.dtype == np.float32
    np.testing.assert_allclose(frame.depth, 1.5)
    with pytest.raises(InvalidInputError) as err:
        _frame(depth_mm)
    assert err.value.argument == "depth_scale"


def test_frame_is_immutable_and_converts_gray() -> None:
    h, w = 4, 6
    cam = CameraIntrinsics(100.0, 100.0, 3.0, 2.0, w, h)
    gray = np.zeros((h, w), np.uint8)
    frame = RGBDFrame(gray, np.ones((h, w), np.float32), cam, np.eye(4))
    assert frame.rgb.shape == (h, w, 3)
    assert isinstance(frame.T_world_camera, Transform)
    with pytest.raises(ValueError, match="read-only"):
        frame.depth[0, 0] = 3.0


@pytest.mark.parametrize(
    ("change", "argument"),
    [
        ({"rgb": np.zeros((4, 6, 3), np.float32)}, "rgb"),
        ({"depth": np.ones((4, 5), np.float32)}, "depth"),
        ({"depth": np.ones((4, 6), bool)}, "depth"),
        ({"T_world_camera": np.zeros((4, 4))}, "T_world_camera"),
        ({"intrinsics": CameraIntrinsics(1.0, 1.0, 0.0, 0.0, 8, 8)}, "intrinsics"),
        ({"timestamp": float("nan")}, "timestamp"),
    ],
    ids=["float-rgb", "depth-shape", "bool-depth", "non-rigid", "intrinsics-size", "nan-time"],
)
def test_frame_rejects_bad_input(change, argument) -> None:
    h, w = 4, 6
    kwargs = {
        "rgb": np.zeros((h, w, 3), np.uint8),
        "depth": np.ones((h, w), np.float32),
        "intrinsics": CameraIntrinsics(100.0, 100.0, 3.0, 2.0, w, h),
        "T_world_camera": np.eye(4),
        **change,
    }
    with pytest.raises(InvalidInputError) as info:
        RGBDFrame(**kwargs)
    assert info.value.argument == argument


def test_element_pose_normalises_and_measures() -> None:
    a = ElementPose([0, 0, 1.0], [0, 0, 2.0])
    np.testing.assert_allclose(a.normal, [0, 0, 1])
    b = ElementPose([3, 4, 1.0], [1, 0, 0])
    assert a.distance_to(b) == pytest.approx(5.0)
    assert a.angle_to(b) == pytest.approx(np.pi / 2)
    assert a == ElementPose([0, 0, 1.0], [0, 0, 1.0])
    assert len({a, ElementPose([0, 0, 1.0], [0, 0, 1.0])}) == 1
    with pytest.raises(InvalidInputError) as err:
        ElementPose([0, 0, 0], [0, 0, 0])
    assert err.value.argument == "normal"
    with pytest.raises(InvalidInputError) as err:
        ElementPose([0, np.nan, 0], [0, 0, 1])
    assert err.value.argument == "center"


def test_motion_primitive_scenefun3d_roundtrip() -> None:
    p = MotionPrimitive(MotionType.ROTATION, [0, 0, 3.0], [1, 2, 3], label="turn")
    rec = p.to_scenefun3d()
    assert rec == {
        "motion_type": "rot",
        "motion_dir": [0.0, 0.0, 1.0],
        "motion_origin": [1.0, 2.0, 3.0],
    }
    back = MotionPrimitive.from_scenefun3d(rec)
    assert back.type is MotionType.ROTATION
    np.testing.assert_allclose(back.axis, p.axis)
    assert MotionPrimitive("translation", [1, 0, 0], [0, 0, 0]).type is MotionType.TRANSLATION


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"type": "wiggle"}, "type"),
        ({"axis": [0, 0, 0]}, "axis"),
        ({"origin": [0, 0]}, "origin"),
    ],
    ids=["unknown-type", "zero-axis", "short-origin"],
)
def test_motion_primitive_rejects_bad_input(kwargs, argument) -> None:
    base = {"type": MotionType.TRANSLATION, "axis": [1, 0, 0], "origin": [0, 0, 0]}
    with pytest.raises(InvalidInputError) as err:
        MotionPrimitive(**{**base, **kwargs})
    assert err.value.argument == argument


def test_scenefun3d_record_errors() -> None:
    with pytest.raises(InvalidInputError) as err:
        MotionPrimitive.from_scenefun3d({"motion_type": "rot", "motion_origin": [0, 0, 0]})
    assert err.value.argument == "record.motion_dir"
    with pytest.raises(InvalidInputError) as err:
        MotionPrimitive.from_scenefun3d(
            {"motion_type": "slide", "motion_dir": [1, 0, 0], "motion_origin": [0, 0, 0]}
        )
    assert err.value.argument == "record.motion_type"


@pytest.mark.parametrize("bad", [0, -3, 1.0, True, "2", None])
def test_check_positive_int_names_the_argument(bad: object) -> None:
    from spotlight._checks import check_positive_int

    with pytest.raises(InvalidInputError) as err:
        check_positive_int("stride", bad)
    assert err.value.argument == "stride"


def test_check_positive_int_returns_a_python_int() -> None:
    from spotlight._checks import check_positive_int

    out = check_positive_int("n", np.int64(3))
    assert out == 3 and type(out) is int
