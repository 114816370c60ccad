from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.cluster.hierarchy import fclusterdata

from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, look_at
from spotlight.lifting import LiftConfig, lift_and_cluster
from spotlight.lifting._candidates import cluster_detections
from spotlight.lifting._cluster import cluster_dbscan, cluster_single_linkage
from spotlight.lifting._lift import LiftedDetections, lift_boxes, lift_detections
from spotlight.types import BBox, Detection, RGBDFrame

K = CameraIntrinsics.from_fov(160, 120, hfov_deg=60)
WALL_X = 2.0


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    pairs = set(zip(a.tolist(), b.tolist(), strict=True))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


def _wall_frame(eye: tuple[float, float, float]) -> RGBDFrame:
    """A camera at ``eye`` looking along +x at the wall x = WALL_X (exact depth)."""
    e = np.asarray(eye, dtype=np.float64)
    T = look_at(e, e + np.array([1.0, 0.0, 0.0]))
    v, u = np.mgrid[0:120, 0:160].astype(np.float64)
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1)
    dir_world = rays @ T.rotation.T
    depth = (WALL_X - e[0]) / dir_world[..., 0]  # z-depth since rays have z = 1
    return RGBDFrame(np.zeros((120, 160, 3), np.uint8), depth.astype(np.float32), K, T)


def _box_at(frame: RGBDFrame, p_world: np.ndarray, half: float = 4.0) -> BBox:
    uv = K.project(frame.T_world_camera.inverse().apply(p_world[None]))[0]
    return BBox(uv[0] - half, uv[1] - half, uv[0] + half, uv[1] + half)


@pytest.mark.parametrize("seed", range(6), ids=lambda s: f"seed{s}")
def test_single_linkage_equals_scipy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 300))
    pts = rng.uniform(0, rng.uniform(0.2, 3), (n, 3))
    t = float(rng.uniform(0.02, 0.4))
    ours = cluster_single_linkage(pts, distance=t)
    ref = fclusterdata(pts, t=t, criterion="distance")
    assert _same_partition(ours, ref)
    assert ours[0] == 0
    assert set(ours.tolist()) == set(range(ours.max() + 1))


def test_single_linkage_dense_clusters_and_chains(rng: np.random.Generator) -> None:
    # dense blobs (big cells, KD-tree path) plus a chain that links two of them
    a = rng.normal([0, 0, 0], 0.01, (3000, 3))
    b = rng.normal([1, 0, 0], 0.01, (3000, 3))
    c = rng.normal([0, 2, 0], 0.01, (3000, 3))
    chain = np.c_[np.linspace(0.05, 0.95, 10), np.zeros(10), np.zeros(10)]
    pts = np.concatenate([a, b, c, chain])
    labels = cluster_single_linkage(pts, distance=0.15)
    assert labels.max() == 1
    assert len(set(labels[:6000].tolist())) == 1
    assert labels[6000] != labels[0]
    sub = rng.choice(len(pts), 1500, replace=False)
    assert _same_partition(
        cluster_single_linkage(pts[sub]), fclusterdata(pts[sub], t=0.15, criterion="distance")
    )


@settings(max_examples=60, deadline=None)
@given(
    pts=arrays(np.float64, st.tuples(st.integers(1, 60), st.just(3)), elements=st.floats(-1, 1)),
    t=st.floats(0.01, 1.0),
)
def test_single_linkage_property(pts: np.ndarray, t: float) -> None:
    ours = cluster_single_linkage(pts, distance=t)
    if len(pts) == 1:
        assert ours.tolist() == [0]
        return
    assert _same_partition(ours, fclusterdata(pts, t=t, criterion="distance"))


def test_single_linkage_bad_input() -> None:
    with pytest.raises(InvalidInputError) as err:
        cluster_single_linkage(np.array([[0.0, np.nan, 0.0]]))
    assert err.value.argument == "points"
    with pytest.raises(InvalidInputError) as err:
        cluster_single_linkage(np.zeros((3, 3)), distance=0)
    assert err.value.argument == "distance"
    assert cluster_single_linkage(np.zeros((0, 3))).shape == (0,)


def test_lift_puts_centres_on_the_wall() -> None:
    targets = [np.array([WALL_X, 0.3, 1.2]), np.array([WALL_X, -0.2, 0.9])]
    frames = [_wall_frame((0.8, 0.0, 1.0)), _wall_frame((1.0, 0.1, 1.1))]
    dets = [[Detection(_box_at(f, p), 0.9) for p in targets] for f in frames]
    lifted = lift_detections(frames, dets)
    assert len(lifted) == 4
    assert lifted.n_no_depth == 0
    for row in range(4):
        p = lifted.points_world[row]
        want = targets[lifted.detection_index[row]]
        assert np.linalg.norm(p - want) < 0.01
    np.testing.assert_array_equal(lifted.frame_index, [0, 0, 1, 1])


def test_lift_drops_and_counts_missing_depth() -> None:
    f = _wall_frame((0.8, 0.0, 1.0))
    depth = f.depth.copy()
    depth[50:70, 70:90] = np.nan
    holed = RGBDFrame(f.rgb, depth, K, f.T_world_camera)
    dets = [[Detection(BBox(76, 56, 84, 64), 0.9), Detection(BBox(10, 10, 20, 20), 0.3)]]
    lifted = lift_detections([holed], dets)
    assert len(lifted) == 1
    assert lifted.n_no_depth == 1
    assert lifted.detection_index.tolist() == [1]
    assert np.isfinite(lifted.points_world).all()
    filtered = lift_detections([holed], dets, min_score=0.5)
    assert (len(filtered), filtered.n_filtered, filtered.n_no_depth) == (0, 1, 1)


def test_lift_and_cluster_keeps_best_detection_and_dedups_classes(rng: np.random.Generator) -> None:
    targets = [
        np.array([WALL_X, 0.3, 1.2]),
        np.array([WALL_X, -0.25, 0.9]),
        np.array([WALL_X, 0.0, 0.8]),
    ]
    frames, dets = [], []
    for i in range(12):
        f = _wall_frame((0.6 + 0.05 * i, rng.uniform(-0.1, 0.1), 1.0))
        per = []
        for j, p in enumerate(targets):
            box = _box_at(f, p)
            jitter = rng.uniform(-1.5, 1.5, 2)
            box = BBox(
                box.x1 + jitter[0], box.y1 + jitter[1], box.x2 + jitter[0], box.y2 + jitter[1]
            )
            # the third element is labelled class 1 in odd frames: a cross-class duplicate
            cls = 1 if (j == 2 and i % 2) else 0
            per.append(Detection(box, float(rng.uniform(0.3, 0.8)), class_id=cls))
        frames.append(f)
        dets.append(per)
    dets[5][0] = Detection(dets[5][0].bbox, 0.99)
    cands = lift_and_cluster(frames, dets, LiftConfig(estimate_poses=True))
    assert len(cands) == 3
    assert cands[0].score == pytest.approx(0.99)
    assert (cands[0].frame_index, cands[0].detection_index) == (5, 0)
    assert cands[0].detection is dets[5][0]
    assert sorted(c.n_members for c in cands) == [12, 12, 12]
    for c in cands:
        d = min(np.linalg.norm(c.center - t) for t in targets)
        assert d < 0.01
        assert c.pose is not None
        assert c.pose.normal @ np.array([-1.0, 0.0, 0.0]) > 0.99
    # without de-duplication the cross-class element splits in two
    lifted = lift_detections(frames, dets)
    assert len(cluster_detections(lifted, merge_distance=0.0)) == 4
    assert len(cluster_detections(lifted, class_aware=False)) == 3
    assert len(cluster_detections(lifted, min_cluster_size=13)) == 0


def test_lift_boxes_array_form_matches() -> None:
    f = _wall_frame((0.8, 0.0, 1.0))
    xyxy = np.array([[70, 50, 80, 60], [10, 10, 20, 20], [100, 80, 110, 90]], float)
    a = lift_boxes([f, f], [1, 0, 1], xyxy, [0.5, 0.6, 0.7])
    assert a.detection_index.tolist() == [0, 0, 1]
    assert a.frame_index.tolist() == [1, 0, 1]
    dets = [
        [Detection(BBox(*xyxy[1]), 0.6)],
        [Detection(BBox(*xyxy[0]), 0.5), Detection(BBox(*xyxy[2]), 0.7)],
    ]
    b = lift_detections([f, f], dets)
    order = np.lexsort((b.detection_index, b.frame_index))
    order_a = np.lexsort((a.detection_index, a.frame_index))
    np.testing.assert_allclose(a.points_world[order_a], b.points_world[order])


def test_bad_inputs() -> None:
    f = _wall_frame((0.8, 0.0, 1.0))
    with pytest.raises(InvalidInputError) as err:
        lift_detections([f], [])
    assert err.value.argument == "detections"
    with pytest.raises(InvalidInputError) as err:
        lift_detections([f], [[BBox(0, 0, 1, 1)]])  # type: ignore[list-item]
    assert err.value.argument == "detections"
    with pytest.raises(InvalidInputError) as err:
        lift_detections(["f"], [[]])  # type: ignore[list-item]
    assert err.value.argument == "frames"
    with pytest.raises(InvalidInputError) as err:
        lift_boxes([f], [1], [[0, 0, 5, 5]], [0.5])
    assert err.value.argument == "frame_index"
    with pytest.raises(InvalidInputError) as err:
        lift_boxes([f], [0], [[0, 0, 5, 5]], [0.5], window=-1)
    assert err.value.argument == "window"
    with pytest.raises(InvalidInputError) as err:
        cluster_detections("x")  # type: ignore[arg-type]
    assert err.value.argument == "lifted"
    empty = lift_detections([f], [[]])
    assert isinstance(empty, LiftedDetections)
    assert len(empty) == 0
    assert cluster_detections(empty) == []


def _dbscan_reference(pts: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    core = (d <= eps).sum(axis=1) >= min_samples
    labels = np.full(len(pts), -1)
    ci = np.flatnonzero(core)
    if len(ci):
        labels[ci] = fclusterdata(pts[ci], t=eps, criterion="distance") if len(ci) > 1 else 0
        for b in np.flatnonzero(~core):
            j = ci[np.argmin(d[b, ci])]
            if d[b, j] <= eps:
                labels[b] = labels[j]
    return labels


@pytest.mark.parametrize("seed", range(5), ids=lambda s: f"seed{s}")
def test_dbscan_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    centers = rng.uniform(0, 2, (4, 3))
    pts = np.concatenate(
        [
            centers[rng.integers(0, 4, 200)] + rng.normal(0, 0.03, (200, 3)),
            rng.uniform(0, 2, (40, 3)),
        ]
    )
    ours = cluster_dbscan(pts, eps=0.1, min_samples=6)
    ref = _dbscan_reference(pts, 0.1, 6)
    np.testing.assert_array_equal(ours < 0, ref < 0)
    assert _same_partition(ours[ours >= 0], ref[ref >= 0])


def test_dbscan_resists_chaining(rng: np.random.Generator) -> None:
    a = rng.normal([0, 0, 0], 0.01, (500, 3))
    b = rng.normal([0.6, 0, 0], 0.01, (500, 3))
    bridge = np.c_[np.linspace(0.06, 0.54, 5), np.zeros(5), np.zeros(5)]  # sparse false positives
    pts = np.concatenate([a, b, bridge])
    assert cluster_single_linkage(pts).max() == 0  # single linkage chains them
    lab = cluster_dbscan(pts, eps=0.15, min_samples=5)
    assert len(set(lab[:1000].tolist())) == 2
    assert lab[0] != lab[500]
    assert cluster_dbscan(pts, min_samples=1).max() == 0
    with pytest.raises(InvalidInputError) as err:
        cluster_dbscan(pts, min_samples=0)
    assert err.value.argument == "min_samples"


def test_cluster_detections_dbscan_drops_noise() -> None:
    pts = np.concatenate([np.tile([1.0, 0.0, 1.0], (10, 1)), [[3.0, 3.0, 1.0]]])
    n = len(pts)
    lifted = LiftedDetections(
        pts,
        np.linspace(0.1, 0.9, n),
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
        np.arange(n, dtype=np.int64),
        np.ones(n),
        n,
        0,
        0,
    )
    assert len(cluster_detections(lifted)) == 2
    cands = cluster_detections(lifted, method="dbscan", min_samples=3)
    assert len(cands) == 1
    assert cands[0].n_members == 10
    with pytest.raises(InvalidInputError) as err:
        cluster_detections(lifted, method="kmeans")  # type: ignore[arg-type]
    assert err.value.argument == "method"


@settings(max_examples=40, deadline=None)
@given(
    boxes=arrays(
        np.float64, st.tuples(st.integers(0, 30), st.just(4)), elements=st.floats(-300, 300)
    ),
    drop=st.floats(0, 1),
    seed=st.integers(0, 50),
)
def test_lift_boxes_any_input(boxes: np.ndarray, drop: float, seed: int) -> None:
    gen = np.random.default_rng(seed)
    f = _wall_frame((0.8, 0.0, 1.0))
    depth = f.depth.copy()
    mask = gen.random(depth.shape) < drop
    depth[mask] = gen.choice(np.array([0.0, np.nan, np.inf, -1.0], np.float32), int(mask.sum()))
    frame = RGBDFrame(f.rgb, depth, K, f.T_world_camera)
    n = len(boxes)
    lifted = lift_boxes([frame], np.zeros(n, np.int64), boxes, gen.uniform(0, 1, n))
    assert len(lifted) + lifted.n_no_depth + lifted.n_filtered == n
    assert np.isfinite(lifted.points_world).all()
    # every lifted point lies on the wall
    np.testing.assert_allclose(lifted.points_world[:, 0], WALL_X, atol=1e-3)
    cands = cluster_detections(lifted)
    assert sum(c.n_members for c in cands) == len(lifted)


def test_lift_and_cluster_pose_failure_keeps_candidate() -> None:
    f = _wall_frame((0.8, 0.0, 1.0))
    depth = np.zeros_like(f.depth)
    depth[60, 70:90] = f.depth[60, 70:90]  # depth in one image row only
    sparse = RGBDFrame(f.rgb, depth, K, f.T_world_camera)
    det = Detection(BBox(75.5, 57.6, 84.5, 62.4), 0.9)
    cands = lift_and_cluster([sparse], [[det]], LiftConfig(estimate_poses=True))
    assert len(cands) == 1  # lifted from the centre row
    assert cands[0].pose is None  # but its points are collinear: no pose, candidate kept


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"window": -1}, "window"),
        ({"min_score": 1.5}, "min_score"),
        ({"distance": 0.0}, "distance"),
        ({"method": "kmeans"}, "method"),
        ({"min_samples": 0}, "min_samples"),
        ({"min_cluster_size": 0}, "min_cluster_size"),
        ({"merge_distance": -0.01}, "merge_distance"),
        ({"eps": 0.1}, "eps"),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_lift_config_rejects_impossible_values(kw: dict[str, object], field: str) -> None:
    with pytest.raises(InvalidInputError) as ei:
        LiftConfig(**kw)  # type: ignore[arg-type]
    assert ei.value.argument == field


def test_lift_and_cluster_needs_a_lift_config() -> None:
    f = _wall_frame((0.8, 0.0, 1.0))
    with pytest.raises(InvalidInputError) as ei:
        lift_and_cluster([f], [[]], {"min_score": 0.5})  # type: ignore[arg-type]
    assert ei.value.argument == "config"
