"""Building a scene graph from an instance-segmented point cloud, and geometric relations."""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from spotlight._checks import as_array, check_in_range, check_positive
from spotlight._typing import BoolArray, FloatArray
from spotlight.errors import InvalidInputError
from spotlight.scene_graph._graph import SceneGraphCore
from spotlight.scene_graph._records import NodeKind, OrientedBox, RelationKind, SceneNode

__all__ = [
    "SCANNET200_SUBSET",
    "InstancePredictions",
    "add_spatial_relations",
    "nodes_from_instances",
    "read_instance_predictions",
    "read_label_mapping",
]

logger = logging.getLogger(__name__)

#: The ScanNet200 ids the SpotLight scan pipeline uses (Mask3D ``mask3d_label_mapping.csv``).
#: Pass the full mapping (``read_label_mapping``) for other classes.
SCANNET200_SUBSET: Mapping[int, str] = {
    7: "cabinet",
    8: "shelf",
    18: "bookshelf",
    25: "drawer",
    28: "lamp",
    44: "end table",
    232: "light switch",
}


class InstancePredictions(NamedTuple):
    """Per-instance point masks with class ids and scores, as Mask3D / OpenMask3D write them."""

    masks: BoolArray  # (M, N) bool, one row per instance over the N scan points
    labels: npt.NDArray[np.int64]  # (M,) int class ids
    scores: FloatArray  # (M,) float in [0, 1]
    mask_files: tuple[str, ...]  # the mask file of each instance, as written in predictions.txt


def read_label_mapping(
    path: str | os.PathLike[str], *, id_column: str = "id", name_column: str = "category"
) -> dict[int, str]:
    """Read a ``class id -> name`` CSV such as Mask3D's ``mask3d_label_mapping.csv``.

    Raises:
        InvalidInputError: For a missing file, missing columns or a non-integer id.
    """
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise InvalidInputError(f"path: cannot read {str(p)!r}: {exc}", argument="path") from exc
    out: dict[int, str] = {}
    for i, row in enumerate(rows, 2):
        if id_column not in row or name_column not in row:
            raise InvalidInputError(
                f"path: {str(p)!r} needs columns {id_column!r} and {name_column!r}", argument="path"
            )
        try:
            out[int(row[id_column])] = str(row[name_column]).strip()
        except ValueError as exc:
            raise InvalidInputError(
                f"path: {str(p)!r} line {i}: id {row[id_column]!r} is not an integer",
                argument="path",
            ) from exc
    return out


def read_instance_predictions(
    predictions_txt: str | os.PathLike[str], *, n_points: int | None = None
) -> InstancePredictions:
    """Read a ScanNet-benchmark-style ``predictions.txt`` and its mask files.

    Each line of ``predictions.txt`` is ``<mask file> <class id> <score>``, the mask file path
    relative to the folder of ``predictions.txt`` (e.g. ``pred_mask/003.txt 28 0.93``); each mask
    file holds one ``0``/``1`` per scan point, one per line (Mask3D, OpenMask3D and the
    SpotLight switch registration write this layout). Blank lines are skipped.

    Args:
        predictions_txt: Path of ``predictions.txt``.
        n_points: Expected number of scan points; every mask must have this length. Without
            it all masks must share the first mask's length.

    Returns:
        :class:`InstancePredictions`.

    Raises:
        InvalidInputError: For a malformed line, a missing or malformed mask file, or a mask of
            the wrong length (the message names the line and file).
    """
    p = Path(predictions_txt)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise InvalidInputError(
            f"predictions_txt: cannot read {str(p)!r}: {exc}", argument="predictions_txt"
        ) from exc
    masks: list[BoolArray] = []
    labels: list[int] = []
    scores: list[float] = []
    files: list[str] = []
    expected = n_points
    for lineno, line in enumerate(lines, 1):
        parts = line.split()
        if not parts:
            continue
        where = f"{p.name} line {lineno}"
        if len(parts) != 3:
            raise InvalidInputError(
                f"predictions_txt: {where}: expected '<mask file> <class id> <score>', got {line!r}",
                argument="predictions_txt",
            )
        rel, label_s, score_s = parts
        try:
            label = int(label_s)
            score = float(score_s)
        except ValueError as exc:
            raise InvalidInputError(
                f"predictions_txt: {where}: class id must be an integer and score a number, got {line!r}",
                argument="predictions_txt",
            ) from exc
        if not 0.0 <= score <= 1.0:
            raise InvalidInputError(
                f"predictions_txt: {where}: score must be in [0, 1], got {score}",
                argument="predictions_txt",
            )
        mask_path = p.parent / rel
        try:
            raw = np.loadtxt(mask_path, dtype=np.float64, ndmin=1)
        except (OSError, ValueError) as exc:
            raise InvalidInputError(
                f"predictions_txt: {where}: cannot read mask file {rel!r}: {exc}",
                argument="predictions_txt",
            ) from exc
        if raw.ndim != 1 or not np.all((raw == 0) | (raw == 1)):
            raise InvalidInputError(
                f"predictions_txt: {where}: mask file {rel!r} must hold one 0/1 value per line",
                argument="predictions_txt",
            )
        if expected is None:
            expected = len(raw)
        if len(raw) != expected:
            raise InvalidInputError(
                f"predictions_txt: {where}: mask file {rel!r} has {len(raw)} values, expected {expected}",
                argument="predictions_txt",
            )
        masks.append(raw.astype(bool))
        labels.append(label)
        scores.append(score)
        files.append(rel)
    mask_arr = np.stack(masks) if masks else np.zeros((0, expected or 0), dtype=bool)
    return InstancePredictions(
        mask_arr, np.asarray(labels, dtype=np.int64), np.asarray(scores), tuple(files)
    )


def _instance_masks(instance_masks: Any, n_points: int) -> list[BoolArray]:
    if isinstance(instance_masks, np.ndarray) and instance_masks.ndim == 2:
        rows: Sequence[Any] = list(instance_masks)
    elif isinstance(instance_masks, (list, tuple)):
        rows = instance_masks
    else:
        raise InvalidInputError(
            "instance_masks: expected an (M, N) bool array or a sequence of (N,) masks, "
            f"got {type(instance_masks).__name__}",
            argument="instance_masks",
        )
    out: list[BoolArray] = []
    for i, m in enumerate(rows):
        a = np.asarray(m)
        if a.ndim != 1 or len(a) != n_points:
            raise InvalidInputError(
                f"instance_masks: instance {i} has a mask of shape {a.shape}, expected ({n_points},) "
                "(one entry per point)",
                argument="instance_masks",
            )
        if a.dtype != bool:
            if not np.issubdtype(a.dtype, np.number) or not np.all((a == 0) | (a == 1)):
                raise InvalidInputError(
                    f"instance_masks: instance {i}: mask must be bool or 0/1",
                    argument="instance_masks",
                )
            a = a.astype(bool)
        out.append(a)
    return out


def nodes_from_instances(
    points: Any,
    colors: Any,
    instance_masks: Any,
    labels: Any,
    scores: Any,
    label_names: Mapping[int, str] | Sequence[str],
    *,
    min_score: float = 0.0,
    id_prefix: str = "instance_",
    gravity_aligned: bool = True,
) -> list[SceneNode]:
    """The nodes of :meth:`SceneGraph.from_instances <spotlight.scene_graph.SceneGraph.from_instances>` (arguments and errors there).

    Returns:
        One node per kept instance, in instance order.
    """
    pts = as_array("points", points, (None, 3))
    N = len(pts)
    cols: FloatArray | None = None
    if colors is not None:
        c = np.asarray(colors)
        if c.shape != (N, 3):
            raise InvalidInputError(
                f"colors: expected shape ({N}, 3) to match points, got {c.shape}", argument="colors"
            )
        cols = c.astype(np.float64) * (255.0 if np.issubdtype(c.dtype, np.floating) else 1.0)
    masks = _instance_masks(instance_masks, N)
    M = len(masks)
    lab = np.asarray(labels)
    sc = as_array("scores", scores, (None,))
    if lab.shape != (M,) or not (M == 0 or np.issubdtype(lab.dtype, np.integer)):
        raise InvalidInputError(
            f"labels: expected ({M},) integer class ids (one per instance), got {lab.shape} {lab.dtype}",
            argument="labels",
        )
    if sc.shape != (M,):
        raise InvalidInputError(
            f"scores: expected ({M},) (one per instance), got {sc.shape}", argument="scores"
        )
    names: Mapping[int, str] = (
        label_names if isinstance(label_names, Mapping) else dict(enumerate(label_names))
    )
    thr = check_in_range("min_score", min_score, 0.0, 1.0)
    nodes: list[SceneNode] = []
    for i, (mask, class_id, score) in enumerate(zip(masks, lab.tolist(), sc.tolist(), strict=True)):
        if class_id not in names:
            raise InvalidInputError(
                f"labels: instance {i} has class id {class_id}, which label_names does not know",
                argument="labels",
            )
        if not 0.0 <= score <= 1.0:
            raise InvalidInputError(
                f"scores: instance {i} has score {score}, outside [0, 1]", argument="scores"
            )
        count = int(mask.sum())
        if count == 0:
            raise InvalidInputError(
                f"instance_masks: instance {i} is empty (no points)", argument="instance_masks"
            )
        if score < thr:
            continue
        inst = pts[mask]
        attrs: dict[str, str | int | float | bool] = {"n_points": count, "instance_index": i}
        if cols is not None:
            mean = cols[mask].mean(axis=0)
            attrs.update(color_r=float(mean[0]), color_g=float(mean[1]), color_b=float(mean[2]))
        nodes.append(
            SceneNode(
                id=f"{id_prefix}{i:04d}",
                label=str(names[class_id]),
                centroid=inst.mean(axis=0),
                class_id=int(class_id),
                box=OrientedBox.from_points(inst, gravity_aligned=gravity_aligned),
                confidence=float(score),
                provenance="instance_segmentation",
                attributes=attrs,
            )
        )
    logger.info("built scene graph: %d of %d instances kept", len(nodes), M)
    return nodes


def add_spatial_relations(
    graph: SceneGraphCore,
    *,
    near_distance: float = 1.0,
    on_tolerance: float = 0.05,
) -> int:
    """Add geometric ``near`` and ``on`` relations.

    ``near`` (both directions, centroids within ``near_distance``
    m, with ``attributes["distance"]``) and ``on`` (a's box bottom within ``on_tolerance`` m of
    b's box top, a's centre above b's footprint, a smaller than b). Switches and lamps take part
    like any node. Existing ``near``/``on`` relations are replaced.

    Returns:
        The number of relations added.
    """
    r = check_positive("near_distance", near_distance)
    tol = check_positive("on_tolerance", on_tolerance, allow_zero=True)
    graph.clear_relations(RelationKind.NEAR)
    graph.clear_relations(RelationKind.ON)
    nodes = list(graph)
    if len(nodes) < 2:
        return 0
    pos = np.stack([n.position for n in nodes])
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    added = 0
    ii, jj = np.nonzero((d <= r) & ~np.eye(len(nodes), dtype=bool))
    for i, j in zip(ii.tolist(), jj.tolist(), strict=True):
        graph.add_relation(
            nodes[i].id, nodes[j].id, RelationKind.NEAR, attributes={"distance": float(d[i, j])}
        )
        added += 1
    boxed = [(n.id, n.box) for n in nodes if n.box is not None and n.kind is not NodeKind.SWITCH]
    for a_id, a_box in boxed:
        a_bottom = float(a_box.corners()[:, 2].min())
        for b_id, b_box in boxed:
            if a_id == b_id or b_box.volume <= a_box.volume:
                continue
            b_top = float(b_box.corners()[:, 2].max())
            if abs(a_bottom - b_top) > tol:
                continue
            column = OrientedBox(
                b_box.center, b_box.extent + np.array([0.0, 0.0, 10.0]), b_box.R_world_box
            )
            if bool(column.contains(a_box.center[None, :])[0]):
                graph.add_relation(a_id, b_id, RelationKind.ON)
                added += 1
    return added
