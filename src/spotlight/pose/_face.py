"""Which fitted layer is the plate's face, and where the plate's centre lies on it.

Given the parallel layers of :mod:`spotlight.pose._layers` (offsets along the outward normal,
larger = nearer the camera), the back-most layer is the wall. The face is the back-most layer
in front of it whose points fill the detection box (a knob or a rocker fills only its middle);
with none, the plate is flush and the wall is its face. The centre of a proud plate is the
middle of the region standing out of the wall — found in the image grid, each pixel classified
by the 3 × 3 majority of "nearer than halfway between wall and face" — measured along the wall's
horizontal and vertical axes: unlike the box centre, it does not move with a loose, tight or
shifted box, nor with perspective.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from spotlight._typing import FloatArray, Vec3
from spotlight.geometry import CameraIntrinsics, Transform, intersect_ray_plane, orthonormal_basis
from spotlight.types import BBox

__all__ = ["FaceChoice", "box_center_on_plane", "choose_face", "plate_center"]

BoolArray = npt.NDArray[np.bool_]


class FaceChoice(NamedTuple):
    """``wall`` and ``face`` are indices into the ascending layer offsets (equal: flush plate)."""

    wall: int
    face: int


def _span(uv: FloatArray, box: BBox) -> float:
    """The smaller of the 2–98 % extents of pixels ``uv`` (N, 2) over the box width / height."""
    if len(uv) < 10:
        return 0.0
    lo = np.percentile(uv, 2, axis=0)
    hi = np.percentile(uv, 98, axis=0)
    return float(min((hi[0] - lo[0]) / box.width, (hi[1] - lo[1]) / box.height))


def choose_face(
    offsets: FloatArray, s: FloatArray, uv: FloatArray, box: BBox, min_span: float
) -> FaceChoice:
    """The wall (back-most layer) and the plate's face among ascending layer ``offsets``.

    The face is the back-most layer in front of the wall such that what stands out beyond halfway to it spans at least ``min_span`` of ``box`` in both
    image axes (a plate fills its box; a knob or rocker on a flush plate only its middle), else
    the wall.

    ``offsets`` (L,) ascending along the outward normal; ``s`` (N,) the points' offsets;
    ``uv`` (N, 2) their pixels.
    """
    inside = (
        (uv[:, 0] >= box.x1) & (uv[:, 0] <= box.x2) & (uv[:, 1] >= box.y1) & (uv[:, 1] <= box.y2)
    )
    for k in range(1, len(offsets)):
        proud = inside & (s > 0.5 * (offsets[0] + offsets[k]))
        if _span(uv[proud], box) >= min_span:
            return FaceChoice(0, k)
    return FaceChoice(0, 0)


def _majority(mask: BoolArray, valid: BoolArray) -> BoolArray:
    """Pixels where more than half of the valid pixels of the 3 × 3 neighbourhood are in ``mask``."""

    def box3(a: BoolArray) -> npt.NDArray[np.int64]:
        p = np.pad(a.astype(np.int64), 1)
        c = p.cumsum(0).cumsum(1)
        c = np.pad(c, ((1, 0), (1, 0)))
        out: npt.NDArray[np.int64] = c[3:, 3:] - c[:-3, 3:] - c[3:, :-3] + c[:-3, :-3]
        return out

    out: BoolArray = (2 * box3(mask & valid) > box3(valid)) & valid
    return out


def plate_center(
    points: FloatArray,
    grid: tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], tuple[int, int]],
    normal: Vec3,
    wall: float,
    front: float,
    face: float,
    up: Vec3,
) -> Vec3 | None:
    """Centre (3,) of the region standing out of the wall, on the face plane, or None if too small.

    The region is the pixels nearer than halfway between the ``wall`` layer and the ``front``
    layer (the face, or a knob on a flush plate); its middle is placed on the ``face`` layer.

    Args:
        points: (N, 3) points of the fit region, metres.
        grid: Each point's (row, col) in the strided crop and the crop's (rows, cols).
        normal: (3,) outward unit normal.
        wall: Offset ``normal · p`` of the wall layer, metres.
        front: Offset of the layer that stands out (> ``wall``), metres.
        face: Offset of the plate's face layer, metres.
        up: (3,) world up, which fixes the plate's horizontal and vertical axes.
    """
    rows, cols, shape = grid
    s = points @ normal
    valid = np.zeros(shape, dtype=bool)
    valid[rows, cols] = True
    proud = np.zeros(shape, dtype=bool)
    proud[rows, cols] = s > 0.5 * (wall + front)
    keep = _majority(proud, valid)[rows, cols]
    if np.count_nonzero(keep) < 10:
        return None
    lat, ver, _ = orthonormal_basis(normal, up)
    q = points[keep]
    a = np.percentile(q @ lat, [2, 98])
    b = np.percentile(q @ ver, [2, 98])
    c: Vec3 = 0.5 * (a[0] + a[1]) * lat + 0.5 * (b[0] + b[1]) * ver + face * normal
    return c


def box_center_on_plane(
    box: BBox,
    K: CameraIntrinsics,
    T_world_camera: Transform,
    normal: Vec3,
    offset: float,
    up: Vec3,
) -> Vec3 | None:
    """The box's centre on the plane ``normal · p + offset = 0`` (world frame), or None.

    The midpoints of the box's left and right edges are cast onto the plane and averaged along
    the plane's horizontal axis, those of the top and bottom edges along its vertical axis:
    unlike the box-centre ray this is not pulled to the far side by perspective (a vertical
    plate edge projects onto the box's side for a camera without roll).
    """
    cam = T_world_camera.translation
    u, v = box.center
    hits = []
    for pu, pv in ((box.x1, v), (box.x2, v), (u, box.y1), (u, box.y2)):
        ray = T_world_camera.rotate(np.array([(pu - K.cx) / K.fx, (pv - K.cy) / K.fy, 1.0]))
        hit = intersect_ray_plane(cam, ray, normal, offset)
        if hit is None:
            return None
        hits.append(hit)
    lat, ver, n = orthonormal_basis(normal, up)
    a = 0.5 * (hits[0] + hits[1]) @ lat
    b = 0.5 * (hits[2] + hits[3]) @ ver
    c: Vec3 = a * lat + b * ver - offset * n
    return c
