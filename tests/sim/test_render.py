from __future__ import annotations

import json

import numpy as np
import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, look_at
from spotlight.sim._catalog import SWITCH_MODELS


@pytest.fixture(scope="module")
def rig() -> sim.World:
    return sim.make_world("test_rig")


@pytest.fixture(scope="module")
def apartment() -> sim.World:
    return sim.make_world("apartment")


def test_make_world_unknown_name_lists_names() -> None:
    with pytest.raises(InvalidInputError, match=r"apartment.*test_rig"):
        sim.make_world("castle")


def test_test_rig_has_nine_distinct_switch_models(rig: sim.World) -> None:
    models = {s.model for s in rig.switches}
    assert len(rig.switches) == 9
    assert models == set(SWITCH_MODELS)
    knob = next(s for s in rig.switches if s.model == "rotary_knob")
    assert knob.buttons[0].protrusion == pytest.approx(0.02)


def test_apartment_requirements(apartment: sim.World) -> None:
    assert len(apartment.switches) >= 6
    assert len(apartment.lamps) >= 6
    assert {lp.kind for lp in apartment.lamps} == {"ceiling", "standing"}
    per_lamp: dict[str, int] = {}
    per_switch: dict[str, int] = {}
    for s, lamp in apartment.wiring:
        per_lamp[lamp] = per_lamp.get(lamp, 0) + 1
        per_switch[s] = per_switch.get(s, 0) + 1
    assert max(per_lamp.values()) >= 2  # two-way lamp
    assert max(per_switch.values()) >= 2  # a switch with two lamps
    assert len(apartment.doors) >= 2
    assert len(apartment.drawers) >= 2
    kinds = [h.kind for h in apartment.handles]
    assert kinds.count("door_handle") >= 2
    assert kinds.count("drawer_handle") >= 2


def test_world_json_roundtrip(tmp_path, apartment: sim.World) -> None:
    path = tmp_path / "w.json"
    apartment.to_json(path)
    back = sim.World.from_json(path)
    assert back.model_dump() == apartment.model_dump()
    assert json.loads(path.read_text())["name"] == "apartment"
    assert sim.World.from_json(apartment.to_json()).wiring == apartment.wiring


def test_world_from_json_rejects_bad_wiring(rig: sim.World) -> None:
    data = json.loads(rig.to_json())
    data["wiring"] = [["s1_push_single", "no_such_lamp"]]
    with pytest.raises(InvalidInputError):
        sim.World.from_json(json.dumps(data))


def test_default_intrinsics() -> None:
    K = sim.default_intrinsics()
    assert (K.width, K.height) == (640, 480)
    assert K.fx == pytest.approx(554.256, rel=1e-3)
    K2 = sim.default_intrinsics(1280, 720)
    assert K2.fx == pytest.approx(2 * K.fx)
    with pytest.raises(InvalidInputError, match="width"):
        sim.default_intrinsics(0, 480)


def _project(K, T: Transform, pts: np.ndarray) -> np.ndarray:
    return K.project(T.inverse().apply(pts))


@pytest.mark.parametrize(
    ("element_id", "yaw"),
    [
        ("s1_push_single", 0.0),
        ("s7_push_black", 20.0),
        ("s9_multi_gang", -25.0),
        ("s8_push_small", 10.0),
    ],
    ids=["push-frontal", "black-20deg", "multigang-25deg", "small-10deg"],
)
def test_truth_box_matches_casing_projection(rig: sim.World, element_id: str, yaw: float) -> None:
    K = sim.default_intrinsics()
    T = sim.look_at_element(rig, element_id, distance=0.5, yaw_deg=yaw)
    out = sim.render(rig, T, K, rng=np.random.default_rng(0), sensor=sim.SensorModel.ideal())
    truth = {t.element_id: t for t in out.truth}
    assert element_id in truth
    sw = rig.element(element_id)
    uv = _project(K, T, sw.outline_points())
    box = truth[element_id].bbox
    expected = (uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
    np.testing.assert_allclose(box.xyxy(), expected, atol=1.0)


def test_truth_box_border_lies_on_an_image_edge(rig: sim.World) -> None:
    K = sim.default_intrinsics()
    T = sim.look_at_element(rig, "s1_push_single", distance=0.45)
    out = sim.render(rig, T, K, rng=np.random.default_rng(0), sensor=sim.SensorModel.ideal())
    box = next(t.bbox for t in out.truth if t.element_id == "s1_push_single")
    gray = out.frame.rgb.astype(np.float64).mean(axis=2)
    row = int(box.center[1])
    grad = np.abs(np.diff(gray[row]))  # grad[i] is between pixel i and i+1, at u = i + 0.5
    for border in (box.x1, box.x2):
        lo, hi = int(border - 3), int(border + 3)
        peak = lo + int(np.argmax(grad[lo:hi])) + 0.5
        assert abs(peak - border) <= 1.0


def test_truth_is_occlusion_aware(apartment: sim.World) -> None:
    K = sim.default_intrinsics()
    w = apartment.copy_world()
    T = sim.look_at_element(w, "sw_kitchen", distance=0.6)
    rng = np.random.default_rng(0)
    visible = {t.element_id for t in sim.render(w, T, K, rng=rng).truth}
    assert "sw_kitchen" in visible
    # from the living room, the kitchen switch is behind the wall
    T_behind = look_at((3.5, 0.7, 1.1), (5.0, 0.7, 1.1))
    hidden = {t.element_id for t in sim.render(w, T_behind, K, rng=rng).truth}
    assert "sw_kitchen" not in hidden


def test_depth_at_known_point_matches_geometry(rig: sim.World) -> None:
    K = sim.default_intrinsics()
    sw = rig.element("s2_push_double_side")
    T = sim.look_at_element(rig, sw.element_id, distance=1.0)
    sensor = sim.SensorModel()
    out = sim.render(rig, T, K, rng=np.random.default_rng(1), sensor=sensor)
    # the centre pixel sees the plate between the two buttons, 1.0 m away
    c = (K.height // 2, K.width // 2)
    patch = out.frame.depth[c[0] - 1 : c[0] + 2, c[1] - 1 : c[1] + 2]
    patch = patch[patch > 0]
    assert len(patch) >= 5
    sigma = sensor.depth_sigma(1.0)
    assert abs(float(np.median(patch)) - 1.0) < 3 * sigma + sensor.depth_quantum
    # noise: spread over a flat wall region is about sigma(z)
    ideal = sim.render(rig, T, K, rng=np.random.default_rng(1), sensor=sim.SensorModel.ideal())
    region = (slice(400, 470), slice(20, 120))
    a, b = out.frame.depth[region], ideal.frame.depth[region]
    ok = (a > 0) & (b > 0)
    resid = (a - b)[ok]
    z = float(np.median(b[ok]))
    assert (
        0.5 * sensor.depth_sigma(z)
        < resid.std()
        < 2.0 * sensor.depth_sigma(z) + sensor.depth_quantum
    )


def test_render_shapes_and_dtypes(rig: sim.World) -> None:
    K = sim.default_intrinsics(320, 240)
    out = sim.render(rig, look_at((1.5, 0, 1.0), (0, 0, 0.9)), K, rng=np.random.default_rng(0))
    assert out.frame.rgb.shape == (240, 320, 3)
    assert out.frame.rgb.dtype == np.uint8
    assert out.frame.depth.dtype == np.float32
    assert out.instance.shape == (240, 320)
    assert len(out.truth) == 9


def test_non_rigid_pose_rejected(rig: sim.World) -> None:
    T = np.eye(4)
    T[0, 0] = 2.0
    with pytest.raises(InvalidInputError, match="T_world_camera"):
        sim.render(rig, T, sim.default_intrinsics(), rng=np.random.default_rng(0))


def test_sky_gives_zero_depth(rig: sim.World) -> None:
    K = sim.default_intrinsics(160, 120)
    T = look_at((1.0, 0.0, 1.0), (1.0, 0.0, 5.0), up=(1.0, 0.0, 0.0))
    out = sim.render(rig, T, K, rng=np.random.default_rng(0))
    assert np.all(out.frame.depth == 0)
    assert out.truth == []


def test_camera_inside_geometry_gives_valid_frame(rig: sim.World) -> None:
    K = sim.default_intrinsics(160, 120)
    # inside the floor slab: every ray meets the slab from inside (back faces)
    eye = np.array([2.0, 0.0, -0.05])
    T = look_at(eye, eye + np.array([1.0, 0.2, 0.0]))
    out = sim.render(rig, T, K, rng=np.random.default_rng(0))
    assert out.frame.depth.shape == (120, 160)
    assert np.all(np.isfinite(out.frame.depth))
    assert np.all(out.frame.depth == 0)


def test_apartment_renders_from_random_poses(apartment: sim.World) -> None:
    rng = np.random.default_rng(3)
    K = sim.default_intrinsics(320, 240)
    seen = 0
    for _ in range(20):
        eye = (rng.uniform(0.3, 7.7), rng.uniform(0.3, 4.7), rng.uniform(0.3, 2.0))
        target = np.asarray(eye) + rng.normal(size=3)
        out = sim.render(apartment, look_at(eye, target), K, rng=rng)
        assert out.frame.rgb.shape == (240, 320, 3)
        assert np.all(np.isfinite(out.frame.depth))
        seen += len(out.truth)
    assert seen > 0


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(
    text=st.one_of(
        st.text(max_size=200), st.dictionaries(st.text(max_size=10), st.integers()).map(json.dumps)
    )
)
def test_world_from_json_rejects_garbage(text: str) -> None:
    if not text.lstrip().startswith("{"):
        text = "{" + text  # keep it a JSON attempt, not a path
    with pytest.raises(InvalidInputError):
        sim.World.from_json(text)


def test_sensor_depth_sigma_grows_quadratically() -> None:
    s = sim.SensorModel()
    assert s.depth_sigma(0.0) == pytest.approx(s.depth_sigma_a)
    assert s.depth_sigma(2.0) - s.depth_sigma_a == pytest.approx(
        4 * (s.depth_sigma(1.0) - s.depth_sigma_a)
    )


def test_door_and_drawer_geometry_follow_state(apartment: sim.World) -> None:
    w = apartment.copy_world()
    d = w.door("door_kitchen")
    h0 = np.asarray(w.element(d.handle_id).center)
    w.set_door_angle(d.door_id, np.pi / 2)
    h1 = np.asarray(w.element(d.handle_id).center)
    # the handle swings about the hinge: same distance from the hinge axis, towards the front
    r0 = np.linalg.norm((h0 - d.hinge_origin)[:2])
    r1 = np.linalg.norm((h1 - d.hinge_origin)[:2])
    assert r0 == pytest.approx(r1, abs=1e-9)
    assert (h1 - h0) @ np.asarray(d.front_normal) > 0.5
    w.set_drawer_extension("drawer_dresser", 10.0)  # clipped to max_extension
    dr = w.drawer("drawer_dresser")
    assert dr.extension == pytest.approx(dr.max_extension)
