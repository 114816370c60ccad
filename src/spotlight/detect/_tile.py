"""Tiled inference for high-resolution frames: overlapping native-scale tiles, boxes merged.

A far view at 1920×1080 letterboxed to 640 shrinks a 36 px switch to 12 px and a 12 px one to
4 px, below what the detector resolves. Tiling runs the detector on ``tile × tile`` windows of
the full-resolution frame (the model's native scale: no resizing) with 25 % overlap, plus one
pass over the whole frame at ``imgsz`` for objects larger than the overlap (close-ups), and
merges the boxes:

1. a tile box that touches a window edge inside the frame is *cut* (the object goes on in the
   neighbouring window);
2. boxes of one class are grouped greedily by score: a box joins the group of a higher-scored
   box when their intersection covers at least ``merge_ios`` of the smaller one (intersection
   over smaller, so a piece inside the whole object joins it);
3. a group becomes (see ``_group_box``) its best whole-frame box if that is longer than the
   overlap, else its best box lying inside its tile, else the union of its cut pieces if that is
   longer than the overlap (an object no tile holds whole), else nothing: an object up to the
   overlap in size lies whole in some tile, so a lone cut sliver, or a small whole-frame box no
   tile confirms, is dropped; its score is the group's highest;
4. ordinary NMS at the caller's IoU threshold, then ``max_det``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from spotlight._typing import FloatArray, ImageU8
from spotlight.detect.metrics import _iou_matrix, box_overlaps
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection

__all__ = [
    "MERGE_IOS",
    "TILE_OVERLAP",
    "Window",
    "detect_tiled",
    "merge_detections",
    "shift_detections",
    "tile_windows",
]

#: Overlap of neighbouring tiles as a fraction of the tile side (a switch up to this share of a
#: tile lies whole inside at least one tile).
TILE_OVERLAP = 0.25

#: Intersection over the smaller box above which two boxes are one object.
MERGE_IOS = 0.5

#: A box edge within this many pixels of an inner window edge counts as cut by it.
_CUT_MARGIN = 2.0


class Window(NamedTuple):
    """One tile: ``x0 ≤ x < x1``, ``y0 ≤ y < y1`` in full-image pixels."""

    x0: int
    y0: int
    x1: int
    y1: int


def _origins(size: int, tile: int, step: int) -> list[int]:
    """Start positions along one axis: every ``step`` px, the last flush with the far edge."""
    if size <= tile:
        return [0]
    out = list(range(0, size - tile, step))
    out.append(size - tile)
    return out


def tile_windows(height: int, width: int, tile: int, overlap: float = TILE_OVERLAP) -> list[Window]:
    """Overlapping ``tile × tile`` windows covering an image (smaller only where the image is).

    Args:
        height: Image height, pixels.
        width: Image width, pixels.
        tile: Window side, pixels (≥ 32).
        overlap: Overlap of neighbours as a fraction of ``tile``, in [0, 0.9].

    Returns:
        Windows row by row; one window ``(0, 0, width, height)`` when the image fits in a tile.

    Raises:
        InvalidInputError: For a non-positive size, ``tile`` < 32 or ``overlap`` outside [0, 0.9].
    """
    for name, v in (("height", height), ("width", width)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise InvalidInputError(
                f"{name}: expected a positive integer, got {v!r}", argument=name
            )
    if isinstance(tile, bool) or not isinstance(tile, (int, np.integer)) or tile < 32:
        raise InvalidInputError(f"tile: expected an integer >= 32, got {tile!r}", argument="tile")
    if not 0.0 <= float(overlap) <= 0.9:
        raise InvalidInputError(
            f"overlap: expected a fraction in [0, 0.9], got {overlap!r}", argument="overlap"
        )
    step = max(1, round(tile * (1.0 - float(overlap))))
    xs = _origins(int(width), int(tile), step)
    ys = _origins(int(height), int(tile), step)
    return [
        Window(x, y, min(x + int(tile), int(width)), min(y + int(tile), int(height)))
        for y in ys
        for x in xs
    ]


def _cut_flags(xyxy: FloatArray, win: Window, height: int, width: int) -> np.ndarray:
    """(N,) bool: the box touches an edge of ``win`` that lies inside the image."""
    m = _CUT_MARGIN
    left = (win.x0 > 0) & (xyxy[:, 0] <= win.x0 + m)
    top = (win.y0 > 0) & (xyxy[:, 1] <= win.y0 + m)
    right = (win.x1 < width) & (xyxy[:, 2] >= win.x1 - m)
    bottom = (win.y1 < height) & (xyxy[:, 3] >= win.y1 - m)
    out: np.ndarray = left | top | right | bottom
    return out


def _ios_matrix(a: FloatArray, b: FloatArray) -> FloatArray:
    """(N, M) intersection over the smaller area of ``xyxy`` boxes."""
    inter, area_a, area_b = box_overlaps(a, b)
    smaller = np.minimum(area_a[:, None], area_b[None, :])
    out: FloatArray = inter / np.maximum(smaller, 1e-9)
    return out


def _group(xyxy: FloatArray, cls: np.ndarray, merge_ios: float) -> list[list[int]]:
    """Greedy groups of box indices (``xyxy`` sorted by descending score)."""
    ios = _ios_matrix(xyxy, xyxy)
    same = cls[:, None] == cls[None, :]
    free = np.ones(len(xyxy), dtype=bool)
    groups = []
    for i in range(len(xyxy)):
        if not free[i]:
            continue
        members = np.flatnonzero(free & same[i] & (ios[i] >= merge_ios))
        members = np.union1d(members, [i]).astype(np.int64)
        free[members] = False
        groups.append([i, *(int(j) for j in members if j != i)])
    return groups


def _nms(xyxy: FloatArray, cls: np.ndarray, iou: float) -> list[int]:
    """Greedy per-class NMS of score-sorted boxes; the kept indices in order."""
    ov = _iou_matrix(xyxy, xyxy)
    keep: list[int] = []
    for i in range(len(xyxy)):
        if all(not (cls[k] == cls[i] and ov[k, i] > iou) for k in keep):
            keep.append(i)
    return keep


#: Kinds of box in a merge: from the whole-frame pass, a tile box inside its tile, a cut one.
_WHOLE_FRAME, _IN_TILE, _CUT = 0, 1, 2


def _group_box(xyxy: FloatArray, kind: np.ndarray, group: list[int], large: float) -> BBox | None:
    """The box a group of one object's boxes (score order) becomes, or ``None`` to drop it.

    A whole-frame box longer than ``large`` (the tile overlap: an object that may not fit in any
    tile) wins; else the best box that lies inside its tile (native scale); else the union of
    cut pieces if it is longer than ``large`` (else the object fitted whole in a neighbouring
    tile that did not see it: a sliver). A small whole-frame box that no tile confirms is
    dropped (the tiles see every small object at full resolution).
    """
    g = np.asarray(group)
    sides = np.maximum(xyxy[g, 2] - xyxy[g, 0], xyxy[g, 3] - xyxy[g, 1])
    for pick in (g[(kind[g] == _WHOLE_FRAME) & (sides > large)], g[kind[g] == _IN_TILE]):
        if pick.size:
            return BBox(*(float(v) for v in xyxy[pick[0]]))
    cut = g[kind[g] == _CUT]
    if not cut.size:
        return None
    x1, y1 = xyxy[cut, 0].min(), xyxy[cut, 1].min()
    x2, y2 = xyxy[cut, 2].max(), xyxy[cut, 3].max()
    if max(x2 - x1, y2 - y1) <= large:
        return None
    return BBox(float(x1), float(y1), float(x2), float(y2))


def _kinds(
    per_window: list[tuple[Window | None, list[Detection]]], height: int, width: int
) -> tuple[list[Detection], np.ndarray]:
    """All detections and their kinds (whole-frame, inside a tile, cut by an inner tile edge)."""
    dets: list[Detection] = []
    kinds: list[np.ndarray] = []
    for win, ds in per_window:
        if not ds:
            continue
        xy = np.array([[d.bbox.x1, d.bbox.y1, d.bbox.x2, d.bbox.y2] for d in ds], dtype=np.float64)
        if win is None:
            kinds.append(np.full(len(ds), _WHOLE_FRAME))
        else:
            kinds.append(np.where(_cut_flags(xy, win, height, width), _CUT, _IN_TILE))
        dets.extend(ds)
    return dets, (np.concatenate(kinds) if kinds else np.zeros(0, dtype=np.int64))


def merge_detections(
    per_window: list[tuple[Window | None, list[Detection]]],
    height: int,
    width: int,
    *,
    iou: float,
    max_det: int,
    large: float,
    merge_ios: float = MERGE_IOS,
) -> list[Detection]:
    """Merge the detections of overlapping windows and a whole-frame pass into one list.

    Args:
        per_window: ``(window, detections)`` pairs, boxes already in full-image pixels; window
            ``None`` for the pass over the whole frame (its boxes are never cut).
        height: Image height, pixels.
        width: Image width, pixels.
        iou: NMS IoU threshold applied after merging.
        max_det: Most detections returned.
        large: The tiles' overlap, pixels: an object up to this long lies whole in some tile.
        merge_ios: Intersection over the smaller box from which two boxes are one object.

    Returns:
        Detections by descending score (see the module docstring for the rule).
    """
    dets, kind = _kinds(per_window, height, width)
    if not dets:
        return []
    order = np.argsort([-d.score for d in dets], kind="stable")
    dets = [dets[int(k)] for k in order]
    kind = kind[order]
    xyxy = np.array([[d.bbox.x1, d.bbox.y1, d.bbox.x2, d.bbox.y2] for d in dets], dtype=np.float64)
    cls = np.array([d.class_id for d in dets], dtype=np.int64)
    merged: list[Detection] = []
    for g in _group(xyxy, cls, merge_ios):
        box = _group_box(xyxy, kind, g, large)
        if box is not None:
            best = dets[g[0]]
            merged.append(Detection(box, best.score, best.class_id, best.label))
    if not merged:
        return []
    mx = np.array([[d.bbox.x1, d.bbox.y1, d.bbox.x2, d.bbox.y2] for d in merged], dtype=np.float64)
    mc = np.array([d.class_id for d in merged], dtype=np.int64)
    keep = _nms(mx, mc, iou)
    return [merged[k] for k in keep][:max_det]


def shift_detections(dets: list[Detection], dx: float, dy: float) -> list[Detection]:
    """Detections of a window moved to full-image pixels (window origin ``(dx, dy)``)."""
    return [
        Detection(
            BBox(d.bbox.x1 + dx, d.bbox.y1 + dy, d.bbox.x2 + dx, d.bbox.y2 + dy),
            d.score,
            d.class_id,
            d.label,
        )
        for d in dets
    ]


def detect_tiled(
    run: Callable[[list[ImageU8], int | tuple[int, int]], list[list[Detection]]],
    rgb: ImageU8,
    *,
    tile: int,
    imgsz: int | tuple[int, int],
    iou: float,
    max_det: int,
) -> list[Detection]:
    """Detect in overlapping native-scale tiles plus one whole-frame pass, boxes merged.

    Args:
        run: Batch detector ``run(images, imgsz)`` (one detection list per image, boxes in the
            pixels of each image it was given).
        rgb: (H, W, 3) uint8 RGB image, already validated.
        tile: Tile side, pixels; an image that fits in one tile gets the whole-frame pass alone,
            unmerged (what ``detect`` without ``tile`` returns).
        imgsz: Inference size of the whole-frame pass.
        iou: NMS IoU threshold of the merge.
        max_det: Most detections returned.

    Returns:
        Detections in full-image pixels by descending score.
    """
    h, w = rgb.shape[:2]
    whole = run([rgb], imgsz)[0]
    if max(h, w) <= tile:
        return whole
    passes: list[tuple[Window | None, list[Detection]]] = [(None, whole)]
    windows = tile_windows(h, w, tile)
    crops = [np.ascontiguousarray(rgb[v.y0 : v.y1, v.x0 : v.x1]) for v in windows]
    for v, ds in zip(windows, run(crops, tile), strict=True):
        passes.append((v, shift_detections(ds, v.x0, v.y0)))
    large = tile * TILE_OVERLAP
    return merge_detections(passes, h, w, iou=iou, max_det=max_det, large=large)
