from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, orthonormal_basis
from spotlight.pose import refinement_viewpoints
from spotlight.pose._views import AUTHORS_VIEW_OFFSETS, consensus_gate, gate_view
from spotlight.types import ElementPose

WALL = ElementPose(np.array([1.0, 0.5, 1.1]), np.array([-1.0, 0.0, 0.0]))


def _check_view(
    T: Transform, pose: ElementPose, distance: float, aim: str, *, cone: bool = True
) -> None:
    R = T.rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    z = R[:, 2]
    to_center = pose.center - T.translation
    assert (T.translation - pose.center) @ pose.normal == pytest.approx(distance)
    if aim == "center":
        # the optical axis passes through the element
        assert np.linalg.norm(np.cross(z, to_center)) < 1e-9
        assert z @ to_center > 0
    else:
        np.testing.assert_allclose(z, -pose.normal, atol=1e-12)
    if cone:
        assert z @ -pose.normal > np.cos(np.radians(30))


@pytest.mark.parametrize("n", [1, 2, 3, 4], ids=lambda n: f"n{n}")
@pytest.mark.parametrize("aim", ["center", "normal"])
def test_authors_pattern(n: int, aim: str) -> None:
    views = refinement_viewpoints(WALL, n, distance=0.3, aim=aim)  # type: ignore[arg-type]
    assert len(views) == n
    lat, ver, _nrm = orthonormal_basis(WALL.normal)
    for T, (dl, dv) in zip(views, AUTHORS_VIEW_OFFSETS, strict=False):
        _check_view(T, WALL, 0.3, aim)
        off = T.translation - WALL.center
        assert off @ lat == pytest.approx(dl)
        assert off @ ver == pytest.approx(dv)
    # right/left are 5 cm either side, all below the centre; the image's "down" is world down
    if n >= 2:
        assert (views[0].translation - views[1].translation) @ lat == pytest.approx(0.1)
    assert all(T.translation[2] < WALL.center[2] for T in views)
    assert all(T.rotation[:, 1] @ np.array([0, 0, -1.0]) > 0.9 for T in views)


def test_right_view_is_to_the_viewers_right() -> None:
    # wall normal -x: a viewer facing +x has world -y on the right
    right = refinement_viewpoints(WALL, 1)[0]
    assert right.translation[1] < WALL.center[1]
    assert right.rotation[:, 0] @ np.array([0.0, -1.0, 0.0]) > 0.98


@pytest.mark.parametrize("n", [5, 8, 12], ids=lambda n: f"ring{n}")
def test_ring_for_many_views(n: int) -> None:
    views = refinement_viewpoints(WALL, n, distance=0.4, ring_radius=0.06)
    assert len(views) == n
    lat, ver, _ = orthonormal_basis(WALL.normal)
    radii = []
    for T in views:
        _check_view(T, WALL, 0.4, "center")
        off = T.translation - WALL.center
        radii.append(np.hypot(off @ lat, off @ ver))
    np.testing.assert_allclose(radii, 0.06)
    assert len({tuple(np.round(T.translation, 6)) for T in views}) == n


@settings(max_examples=50, deadline=None)
@given(
    nx=st.floats(-1, 1),
    ny=st.floats(-1, 1),
    nz=st.floats(-1, 1),
    n=st.integers(1, 9),
    d=st.floats(0.05, 2.0),
)
def test_any_normal_gives_rigid_views_aimed_at_the_element(
    nx: float, ny: float, nz: float, n: int, d: float
) -> None:
    if np.linalg.norm([nx, ny, nz]) < 1e-3:
        return
    pose = ElementPose(np.array([0.2, -0.3, 0.8]), np.array([nx, ny, nz]))
    for T in refinement_viewpoints(pose, n, distance=d):
        _check_view(T, pose, d, "center", cone=False)


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"n": 0}, "n"),
        ({"n": 2, "distance": 0.0}, "distance"),
        ({"n": 2, "aim": "up"}, "aim"),
        ({"n": True}, "n"),
    ],
    ids=["n0", "distance", "aim", "bool"],
)
def test_bad_arguments(kwargs: dict[str, object], arg: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        refinement_viewpoints(WALL, **kwargs)  # type: ignore[arg-type]
    assert err.value.argument == arg
    with pytest.raises(InvalidInputError) as err:
        refinement_viewpoints("pose", 2)  # type: ignore[arg-type]
    assert err.value.argument == "pose"


def test_gate_accepts_nearest_within_5cm() -> None:
    coarse = WALL
    near = ElementPose(WALL.center + np.array([0, 0.03, 0.01]), WALL.normal)
    far = ElementPose(WALL.center + np.array([0, 0.3, 0]), WALL.normal)
    g = gate_view(coarse, [far, near])
    assert g.accepted
    assert g.index == 1
    assert g.pose is near
    assert g.distance == pytest.approx(np.hypot(0.03, 0.01))


def test_gate_rejects_view_beyond_5cm() -> None:
    off = ElementPose(WALL.center + np.array([0, 0.051, 0]), WALL.normal)
    g = gate_view(WALL, [off])
    assert not g.accepted
    assert g.pose is None
    assert g.index == 0
    assert gate_view(WALL, [off], max_distance=0.1).accepted
    empty = gate_view(WALL, [])
    assert not empty.accepted
    assert empty.index == -1
    assert np.isinf(empty.distance)
    with pytest.raises(InvalidInputError) as err:
        gate_view(WALL, [off], max_distance=-1)
    assert err.value.argument == "max_distance"
    with pytest.raises(InvalidInputError) as err:
        gate_view(WALL, [WALL.center])  # type: ignore[list-item]
    assert err.value.argument == "candidates"


def _at(*offset: float) -> ElementPose:
    return ElementPose(WALL.center + np.array(offset), WALL.normal)


def test_consensus_gate_accepts_views_that_drifted_together() -> None:
    # every close-up sees the element ~6 cm off the coarse pose (drift), a neighbour 35 cm off
    views = [
        [_at(0, 0.06, 0.0), _at(0, 0.35, 0)],
        [_at(0, 0.062, 0.004)],
        [],
        [_at(0, 0.35, 0), _at(0, 0.058, -0.003)],
    ]
    assert not any(gate_view(WALL, v).accepted for v in views)
    assert consensus_gate(WALL, views) == [0, 0, None, 1]


def test_consensus_gate_needs_agreement_and_the_search_radius() -> None:
    scattered = [[_at(0, 0.06, 0)], [_at(0, -0.07, 0)], [_at(0, 0, 0.09)]]
    assert consensus_gate(WALL, scattered) == [None, None, None]
    assert consensus_gate(WALL, scattered[:1]) == [None]  # one view is no consensus
    assert consensus_gate(WALL, scattered[:1], min_views=1) == [0]
    neighbours = [[_at(0, 0.35, 0)], [_at(0, 0.351, 0)]]  # agree, but too far from the target
    assert consensus_gate(WALL, neighbours) == [None, None]
    assert consensus_gate(WALL, neighbours, search_radius=0.4) == [0, 0]


def test_consensus_gate_prefers_the_larger_group_then_the_nearer() -> None:
    two_groups = [[_at(0, 0.06, 0)], [_at(0, 0.061, 0)], [_at(0, -0.1, 0)], [_at(0, -0.101, 0)]]
    assert consensus_gate(WALL, two_groups) == [0, 0, None, None]  # tie: the nearer group
    larger = [*two_groups, [_at(0, -0.099, 0)]]
    assert consensus_gate(WALL, larger) == [None, None, 0, 0, 0]


def test_consensus_gate_bad_input() -> None:
    with pytest.raises(InvalidInputError) as err:
        consensus_gate(WALL.center, [])  # type: ignore[arg-type]
    assert err.value.argument == "coarse"
    with pytest.raises(InvalidInputError) as err:
        consensus_gate(WALL, [], search_radius=0)
    assert err.value.argument == "search_radius"
    with pytest.raises(InvalidInputError) as err:
        consensus_gate(WALL, [], min_views=0)
    assert err.value.argument == "min_views"
    with pytest.raises(InvalidInputError) as err:
        consensus_gate(WALL, [[WALL.center]])  # type: ignore[list-item]
    assert err.value.argument == "candidates"
