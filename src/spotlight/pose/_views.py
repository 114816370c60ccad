"""Close-up refinement viewpoints, the authors' 5 cm view gate and its drift-tolerant fallback."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from spotlight._checks import as_unit_vector, check_positive, check_positive_int
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, look_at, orthonormal_basis, transform_from_rt
from spotlight.types import ElementPose

__all__ = [
    "AUTHORS_VIEW_OFFSETS",
    "ViewGate",
    "consensus_gate",
    "gate_view",
    "refinement_viewpoints",
]

logger = logging.getLogger(__name__)

#: The authors' close-up views (right, left, bot, top) as (rightward, upward) offsets in metres
#: as seen by a viewer facing the element (rightward = up × normal, upward = normal × rightward).
#: Their x offset (the distance along the normal) is the ``distance`` argument.
AUTHORS_VIEW_OFFSETS: tuple[tuple[float, float], ...] = (
    (+0.05, -0.04),  # right
    (-0.05, -0.04),  # left
    (0.00, -0.10),  # bot
    (0.00, -0.02),  # top (still below the centre)
)


def refinement_viewpoints(
    pose: ElementPose,
    n: int,
    *,
    distance: float = 0.3,
    ring_radius: float = 0.06,
    aim: Literal["center", "normal"] = "center",
    up: Any = (0.0, 0.0, 1.0),
) -> list[Transform]:
    """Camera poses ``T_world_camera`` for ``n`` close-up views of an element.

    For ``n <= 4`` the authors' pattern (right, left, bot, top: ±5 cm lateral and 2–10 cm below
    the centre, ``distance`` in front along the normal); for ``n > 4`` a ring of radius
    ``ring_radius`` about the normal axis, starting on the right (then up, left, down).

    Args:
        pose: The (coarse) element pose, world frame.
        n: Number of views (>= 1).
        distance: Camera distance in front of the surface along the normal, metres.
        ring_radius: Lateral radius of the ring for ``n > 4``, metres.
        aim: ``"center"``: each OpenCV camera's optical axis passes through the element centre
            (image "down" as close to ``-up`` as possible). ``"normal"``: every camera looks
            along ``-normal`` with the same orientation (the authors' identity relative rotation).
        up: World up direction used for the surface frame and the image orientation.

    Returns:
        ``n`` validated rigid :class:`~spotlight.geometry.Transform` (world ← camera).

    Raises:
        InvalidInputError: For ``n < 1``, a non-positive ``distance`` or a bad ``aim``.
    """
    if not isinstance(pose, ElementPose):
        raise InvalidInputError(
            f"pose: expected an ElementPose, got {type(pose).__name__}", argument="pose"
        )
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidInputError(f"n: must be an integer >= 1, got {n!r}", argument="n")
    dist = check_positive("distance", distance)
    radius = check_positive("ring_radius", ring_radius)
    if aim not in ("center", "normal"):
        raise InvalidInputError(f"aim: must be 'center' or 'normal', got {aim!r}", argument="aim")
    up_v = as_unit_vector("up", up)
    # lateral = up × normal is the viewer's right when facing the element
    lateral, vertical, normal = orthonormal_basis(pose.normal, up_v)
    if n <= 4:
        offsets = list(AUTHORS_VIEW_OFFSETS[: int(n)])
    else:
        theta = 2 * np.pi * np.arange(int(n)) / int(n)
        # theta = 0 is the right view, then up, left, down
        offsets = [(radius * float(np.cos(t)), radius * float(np.sin(t))) for t in theta]
    views: list[Transform] = []
    for dl, dv in offsets:
        eye = pose.center + dist * normal + dl * lateral + dv * vertical
        if aim == "center":
            views.append(look_at(eye, pose.center, up_v))
        else:
            # camera z = -normal, x = lateral (image right = viewer's right), y = z × x (down)
            z = -normal
            x = lateral
            y = np.cross(z, x)
            R = np.stack([x, y, z], axis=1)
            views.append(Transform(transform_from_rt(R, eye), "world", "camera"))
    return views


@dataclass(frozen=True, slots=True)
class ViewGate:
    """Outcome of :func:`gate_view`.

    Attributes:
        accepted: Whether the nearest candidate lies within ``max_distance`` of the coarse pose.
        index: Index of the nearest candidate (-1 when there were none).
        distance: Its centre distance to the coarse pose, metres (inf when there were none).
        pose: The accepted pose, or None when the view is rejected.
    """

    accepted: bool
    index: int
    distance: float
    pose: ElementPose | None


def gate_view(
    coarse: ElementPose,
    candidates: Sequence[ElementPose],
    *,
    max_distance: float = 0.05,
) -> ViewGate:
    """The authors' view gate: keep the candidate nearest the coarse pose if within ``max_distance``.

    In a close-up view every detected element gets a pose; the one nearest the coarse estimate
    is taken, and the whole view is rejected when it is more than ``max_distance`` away (5 cm in
    ``light_switch_demo``; 10 cm in their scene-graph demo).

    Args:
        coarse: The coarse pose the views refine, world frame.
        candidates: Poses estimated in one view, world frame (may be empty).
        max_distance: Acceptance radius, metres (> 0).

    Returns:
        A :class:`ViewGate`.
    """
    if not isinstance(coarse, ElementPose):
        raise InvalidInputError(
            f"coarse: expected an ElementPose, got {type(coarse).__name__}", argument="coarse"
        )
    radius = check_positive("max_distance", max_distance)
    cands = list(candidates)
    for i, c in enumerate(cands):
        if not isinstance(c, ElementPose):
            raise InvalidInputError(
                f"candidates[{i}]: expected an ElementPose, got {type(c).__name__}",
                argument="candidates",
            )
    if not cands:
        return ViewGate(False, -1, float("inf"), None)
    d = np.linalg.norm(np.stack([c.center for c in cands]) - coarse.center, axis=1)
    i = int(np.argmin(d))
    ok = bool(d[i] <= radius)
    if not ok:
        logger.debug("view rejected: nearest pose %.3f m from the coarse one", d[i])
    return ViewGate(ok, i, float(d[i]), cands[i] if ok else None)


def consensus_gate(
    coarse: ElementPose,
    views: Sequence[Sequence[ElementPose]],
    *,
    max_distance: float = 0.05,
    search_radius: float = 0.15,
    min_views: int = 2,
) -> list[int | None]:
    """Accept the views that agree with each other when :func:`gate_view` accepted none.

    Odometry drift between the coarse look and the close-ups shifts every close-up estimate by
    the same few centimetres, so all of them can miss the coarse pose's ``max_distance`` while
    agreeing with each other. Each view proposes its candidate nearest the coarse pose if within
    ``search_radius``; the largest group of proposals lying within ``max_distance`` of one of
    them (ties: the group whose centre is nearest the coarse pose) is accepted if it has at
    least ``min_views`` views.

    Args:
        coarse: The coarse pose the views refine, world frame.
        views: Per view, the poses estimated in it (world frame; may be empty).
        max_distance: Agreement radius, metres (> 0; the view gate's radius).
        search_radius: Largest distance of a proposal from the coarse pose, metres (> 0).
        min_views: Fewest agreeing views accepted (>= 1).

    Returns:
        Per view, the index of its accepted candidate, or ``None``; all ``None`` without
        consensus.
    """
    if not isinstance(coarse, ElementPose):
        raise InvalidInputError(
            f"coarse: expected an ElementPose, got {type(coarse).__name__}", argument="coarse"
        )
    radius = check_positive("max_distance", max_distance)
    search = check_positive("search_radius", search_radius)
    min_views = check_positive_int("min_views", min_views)
    gates = [gate_view(coarse, cands, max_distance=search) for cands in views]
    found = [v for v, g in enumerate(gates) if g.pose is not None]  # views with a proposal
    if len(found) < min_views:
        return [None] * len(views)
    p = np.stack([gates[v].pose.center for v in found])  # type: ignore[union-attr]
    near = np.linalg.norm(p[:, None] - p[None], axis=2) <= radius  # (F, F)
    size = near.sum(axis=1)
    offset = np.array([np.linalg.norm(p[row].mean(axis=0) - coarse.center) for row in near])
    anchor = int(np.lexsort((offset, -size))[0])
    if size[anchor] < min_views:
        return [None] * len(views)
    members = {found[k] for k in np.flatnonzero(near[anchor])}
    return [g.index if v in members else None for v, g in enumerate(gates)]
