"""Detection datasets: ultralytics-style YOLO folders (``data.yaml``) and COCO JSON, validated.

A dataset is a list of :class:`Sample` (an image path, its size and its boxes) plus class names.
Every label problem found while loading is collected into a :class:`DatasetReport` with the
file path and line; ``on_error="skip"`` drops the affected images (and logs each problem),
``on_error="raise"`` raises one :class:`~spotlight.errors.InvalidInputError` listing them all.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from spotlight._typing import FloatArray
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

__all__ = [
    "IMAGE_SUFFIXES",
    "DatasetReport",
    "DetectionDataset",
    "LabelIssue",
    "Sample",
    "load_coco_dataset",
    "load_dataset_splits",
    "load_yolo_dataset",
    "save_coco_json",
    "save_yolo_dataset",
    "split_dataset",
]

logger = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
OnError = Literal["skip", "raise"]
_TOL = 1e-6


@dataclass(frozen=True)
class LabelIssue:
    """One problem found in a label source.

    Attributes:
        path: The label file (or COCO JSON, or image) the problem is in.
        line: 1-based line in a YOLO label file, or the annotation id in COCO JSON; None if n/a.
        problem: What is wrong.
    """

    path: Path
    line: int | None
    problem: str

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line is not None else str(self.path)
        return f"{where}: {self.problem}"


@dataclass(frozen=True)
class DatasetReport:
    """What loading found: counts and every label problem."""

    source: str
    n_images: int
    n_boxes: int
    n_skipped: int
    issues: tuple[LabelIssue, ...] = ()

    @property
    def ok(self) -> bool:
        """No problems found."""
        return not self.issues

    def summary(self) -> str:
        """A multi-line human-readable account, one line per problem."""
        head = (
            f"{self.source}: {self.n_images} usable images, {self.n_boxes} boxes, "
            f"{self.n_skipped} skipped, {len(self.issues)} problems"
        )
        return "\n".join([head, *(f"  {i}" for i in self.issues)])


@dataclass(frozen=True)
class Sample:
    """One labelled image.

    Attributes:
        image: Path of the image file.
        width: Image width in pixels.
        height: Image height in pixels.
        classes: (N,) int64 class ids.
        boxes: (N, 4) float64 ``x1, y1, x2, y2`` in full-image pixels.
    """

    image: Path
    width: int
    height: int
    classes: np.ndarray
    boxes: FloatArray

    def bboxes(self) -> list[tuple[int, BBox]]:
        """The labels as ``(class_id, BBox)`` pairs (degenerate boxes dropped)."""
        out = []
        for c, b in zip(self.classes.tolist(), self.boxes, strict=True):
            if b[2] > b[0] and b[3] > b[1]:
                out.append((int(c), BBox(*(float(v) for v in b))))
        return out

    def yolo_lines(self) -> list[str]:
        """Label lines ``class cx cy w h`` normalised to the image size."""
        s = np.array([self.width, self.height, self.width, self.height], dtype=np.float64)
        xyxy = self.boxes / s
        lines = []
        for c, (x1, y1, x2, y2) in zip(self.classes.tolist(), xyxy, strict=True):
            lines.append(
                f"{int(c)} {(x1 + x2) / 2:.6f} {(y1 + y2) / 2:.6f} {x2 - x1:.6f} {y2 - y1:.6f}"
            )
        return lines


@dataclass(frozen=True)
class DetectionDataset:
    """Labelled images with class names and the report of how they were loaded."""

    samples: tuple[Sample, ...]
    names: tuple[str, ...]
    report: DatasetReport = field(default_factory=lambda: DatasetReport("", 0, 0, 0))

    def __len__(self) -> int:
        return len(self.samples)

    @property
    def n_boxes(self) -> int:
        """Total number of boxes."""
        return sum(int(s.classes.size) for s in self.samples)

    def ground_truth(self) -> dict[str, list[tuple[int, BBox]]]:
        """Image id (``str`` of the index and path) → ``(class_id, BBox)`` list, for metrics."""
        return {_image_key(i, s): s.bboxes() for i, s in enumerate(self.samples)}

    def subset(self, indices: Iterable[int]) -> DetectionDataset:
        """The samples at ``indices`` (order kept), same names."""
        samples = tuple(self.samples[i] for i in indices)
        rep = replace(
            self.report,
            n_images=len(samples),
            n_boxes=sum(int(s.classes.size) for s in samples),
        )
        return DetectionDataset(samples, self.names, rep)


def _image_key(i: int, s: Sample) -> str:
    return f"{i}:{s.image}"


# ---------------------------------------------------------------------------------------------
# image helpers
# ---------------------------------------------------------------------------------------------
def _image_size(path: Path) -> tuple[int, int] | None:
    """(width, height) by decoding the image, or None when it cannot be read."""
    import cv2

    data = np.fromfile(str(path), dtype=np.uint8) if path.is_file() else None
    if data is None or data.size == 0:
        return None
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if img is None:
        return None
    return int(img.shape[1]), int(img.shape[0])


def _label_path(image: Path) -> Path:
    """Ultralytics rule: the last ``images`` folder in the path becomes ``labels``, suffix .txt."""
    parts = list(image.parts)
    for i in range(len(parts) - 2, -1, -1):
        if parts[i] == "images":
            parts[i] = "labels"
            return Path(*parts).with_suffix(".txt")
    return image.with_suffix(".txt")


def _parse_label_file(
    path: Path, nc: int, width: int, height: int
) -> tuple[np.ndarray, FloatArray, list[LabelIssue]]:
    """Parse one YOLO label file; returns classes, xyxy pixel boxes and its problems."""
    issues: list[LabelIssue] = []
    classes: list[int] = []
    boxes: list[list[float]] = []
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        return (
            np.zeros(0, np.int64),
            np.zeros((0, 4)),
            [LabelIssue(path, None, f"cannot read: {exc}")],
        )
    seen: set[tuple[str, ...]] = set()
    for lineno, raw in enumerate(text.splitlines(), 1):
        cols = raw.split()
        if not cols:
            continue
        if len(cols) != 5:
            issues.append(
                LabelIssue(path, lineno, f"expected 5 columns 'class cx cy w h', got {len(cols)}")
            )
            continue
        try:
            vals = [float(c) for c in cols]
        except ValueError:
            issues.append(LabelIssue(path, lineno, f"non-numeric value in {raw.strip()!r}"))
            continue
        if not all(math.isfinite(v) for v in vals):
            issues.append(LabelIssue(path, lineno, f"non-finite value in {raw.strip()!r}"))
            continue
        c, cx, cy, w, h = vals
        if c != int(c) or c < 0:
            issues.append(
                LabelIssue(path, lineno, f"class {cols[0]!r} is not a non-negative integer")
            )
            continue
        if int(c) >= nc:
            issues.append(
                LabelIssue(path, lineno, f"unknown class {int(c)} (dataset has {nc} classes)")
            )
            continue
        bad = [
            n
            for n, v in (("cx", cx), ("cy", cy), ("w", w), ("h", h))
            if not (-_TOL <= v <= 1 + _TOL)
        ]
        if bad:
            issues.append(
                LabelIssue(path, lineno, f"{', '.join(bad)} outside [0, 1] in {raw.strip()!r}")
            )
            continue
        if w <= 0 or h <= 0:
            issues.append(LabelIssue(path, lineno, f"zero or negative box size in {raw.strip()!r}"))
            continue
        key = tuple(cols)
        if key in seen:
            logger.debug("%s:%d: duplicate label line dropped", path, lineno)
            continue
        seen.add(key)
        x1 = max(cx - w / 2, 0.0) * width
        y1 = max(cy - h / 2, 0.0) * height
        x2 = min(cx + w / 2, 1.0) * width
        y2 = min(cy + h / 2, 1.0) * height
        if x2 - x1 <= 0 or y2 - y1 <= 0:
            issues.append(LabelIssue(path, lineno, "box has no area inside the image"))
            continue
        classes.append(int(c))
        boxes.append([x1, y1, x2, y2])
    return (
        np.asarray(classes, dtype=np.int64),
        np.asarray(boxes, dtype=np.float64).reshape(-1, 4),
        issues,
    )


def _finish(
    source: str,
    samples: list[Sample],
    names: Sequence[str],
    issues: list[LabelIssue],
    n_skipped: int,
    on_error: OnError,
) -> DetectionDataset:
    report = DatasetReport(
        source=source,
        n_images=len(samples),
        n_boxes=sum(int(s.classes.size) for s in samples),
        n_skipped=n_skipped,
        issues=tuple(issues),
    )
    if issues:
        if on_error == "raise":
            raise InvalidInputError(
                f"data: {len(issues)} label problems in {source}:\n" + report.summary(),
                argument="data",
            )
        for issue in issues:
            logger.warning("skipped: %s", issue)
        logger.warning(
            "%s: %d images skipped for %d label problems", source, n_skipped, len(issues)
        )
    return DetectionDataset(tuple(samples), tuple(names), report)


def _check_on_error(on_error: str) -> OnError:
    if on_error not in ("skip", "raise"):
        raise InvalidInputError(
            f"on_error: must be 'skip' or 'raise', got {on_error!r}", argument="on_error"
        )
    return on_error  # type: ignore[return-value]


# ---------------------------------------------------------------------------------------------
# YOLO
# ---------------------------------------------------------------------------------------------
def _parse_names(raw: Any, where: Path) -> list[str]:
    if isinstance(raw, Mapping):
        try:
            keys = sorted(int(k) for k in raw)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"data: names in {where} must map integer ids to names", argument="data"
            ) from exc
        if keys != list(range(len(keys))):
            raise InvalidInputError(
                f"data: names ids in {where} must be 0..{len(keys) - 1}, got {keys}",
                argument="data",
            )
        return [str(raw[k] if k in raw else raw[str(k)]) for k in keys]
    if isinstance(raw, (list, tuple)) and raw:
        return [str(n) for n in raw]
    raise InvalidInputError(
        f"data: {where} needs 'names' (a list or an id → name mapping)", argument="data"
    )


def _read_yaml(path: Path) -> dict[str, Any]:
    import yaml

    if not path.is_file():
        raise InvalidInputError(
            f"data: no dataset file at {path.resolve()}", argument="data", got=str(path.resolve())
        )
    try:
        cfg = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise InvalidInputError(f"data: {path} is not valid YAML: {exc}", argument="data") from exc
    if not isinstance(cfg, dict):
        raise InvalidInputError(f"data: {path} must hold a mapping", argument="data")
    return cfg


def _dataset_root(cfg: Mapping[str, Any], yaml_path: Path | None) -> Path:
    base = yaml_path.parent if yaml_path is not None else Path.cwd()
    root = Path(str(cfg.get("path", ".")))
    return root if root.is_absolute() else (base / root)


def _images_of(entry: Any, root: Path) -> list[Path]:
    """Image paths of one split entry: a folder, a .txt list, an image, or a list of those."""
    entries = entry if isinstance(entry, (list, tuple)) else [entry]
    images: list[Path] = []
    for e in entries:
        p = Path(str(e))
        p = p if p.is_absolute() else root / p
        if p.is_dir():
            images.extend(sorted(q for q in p.rglob("*") if q.suffix.lower() in IMAGE_SUFFIXES))
        elif p.is_file() and p.suffix.lower() == ".txt":
            for line in p.read_text(encoding="utf-8").splitlines():
                line = line.strip()
                if line:
                    q = Path(line)
                    images.append(q if q.is_absolute() else (p.parent / q))
        elif p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES:
            images.append(p)
        else:
            raise InvalidInputError(
                f"data: split entry {e!r} resolves to {p.resolve()}, which does not exist",
                argument="data",
                got=str(p.resolve()),
            )
    return images


def load_yolo_dataset(
    data: str | os.PathLike[str] | Mapping[str, Any],
    split: str = "train",
    *,
    on_error: OnError = "skip",
    single_cls: bool = False,
) -> DetectionDataset:
    """Load one split of an ultralytics-style YOLO dataset, validating every label file.

    Args:
        data: Path to a ``data.yaml`` (keys ``path``, ``train``/``val``/``test``, ``names``),
            or the same mapping. ``path`` is relative to the YAML file's folder (or the working
            directory for a mapping); a split is a folder of images, a ``.txt`` list of image
            paths (relative to the list's folder), or a list of those. Labels are found by
            replacing the last ``images`` folder with ``labels`` and the suffix with ``.txt``.
            A missing label file means an image without boxes.
        split: Which split to read, e.g. ``"train"``, ``"val"``, ``"test"``.
        on_error: ``"skip"`` drops images with bad labels (every problem is logged and kept in
            ``report``); ``"raise"`` raises after checking all files.
        single_cls: Collapse all classes into one class ``"switch"``-style class 0 (named after
            the first name).

    Returns:
        The :class:`DetectionDataset`.

    Raises:
        InvalidInputError: If the file or a split path does not exist (the message gives the
            resolved path), the YAML is malformed, the split is missing, there are label problems
            with ``on_error="raise"``, or no usable image remains.
    """
    on_error = _check_on_error(on_error)
    yaml_path: Path | None = None
    if isinstance(data, Mapping):
        cfg = dict(data)
    else:
        yaml_path = Path(data)
        cfg = _read_yaml(yaml_path)
    where = yaml_path if yaml_path is not None else Path("<mapping>")
    names = _parse_names(cfg.get("names"), where)
    if "nc" in cfg and int(cfg["nc"]) != len(names):
        raise InvalidInputError(
            f"data: nc={cfg['nc']} but {len(names)} names in {where}", argument="data"
        )
    if cfg.get(split) in (None, ""):
        raise InvalidInputError(f"data: {where} has no {split!r} split", argument="split")
    root = _dataset_root(cfg, yaml_path)
    if not root.is_dir():
        raise InvalidInputError(
            f"data: dataset root {root.resolve()} does not exist",
            argument="data",
            got=str(root.resolve()),
        )
    images = _images_of(cfg[split], root)
    nc = len(names)
    samples: list[Sample] = []
    issues: list[LabelIssue] = []
    skipped = 0
    for img in images:
        size = _image_size(img)
        if size is None:
            issues.append(LabelIssue(img, None, "missing or unreadable image"))
            skipped += 1
            continue
        w, h = size
        lab = _label_path(img)
        if lab.is_file():
            cls, boxes, problems = _parse_label_file(lab, nc, w, h)
        else:
            cls, boxes, problems = np.zeros(0, np.int64), np.zeros((0, 4)), []
        if problems:
            issues.extend(problems)
            skipped += 1
            continue
        if single_cls:
            cls = np.zeros_like(cls)
        samples.append(Sample(img, w, h, cls, boxes))
    # label files whose image is missing
    for d in sorted({_label_path(p).parent for p in images}):
        for lab in sorted(d.glob("*.txt")) if d.is_dir() else []:
            if not any(
                _image_path_for(lab, s).is_file()
                for s in (*IMAGE_SUFFIXES, *(x.upper() for x in IMAGE_SUFFIXES))
            ):
                issues.append(LabelIssue(lab, None, "label file has no matching image"))
    out_names = [names[0]] if single_cls else names
    ds = _finish(f"{where} [{split}]", samples, out_names, issues, skipped, on_error)
    if len(ds) == 0:
        raise InvalidInputError(
            f"data: no usable images in split {split!r} of {where} (root {root.resolve()}):\n"
            + ds.report.summary(),
            argument="data",
        )
    return ds


def _image_path_for(label: Path, suffix: str) -> Path:
    parts = list(label.parts)
    for i in range(len(parts) - 2, -1, -1):
        if parts[i] == "labels":
            parts[i] = "images"
            break
    return Path(*parts).with_suffix(suffix)


def load_dataset_splits(
    data: str | os.PathLike[str] | Mapping[str, Any],
    splits: Sequence[str] = ("train", "val"),
    *,
    on_error: OnError = "skip",
    single_cls: bool = False,
) -> dict[str, DetectionDataset]:
    """Several splits of a YOLO ``data.yaml`` at once (see :func:`load_yolo_dataset`)."""
    return {s: load_yolo_dataset(data, s, on_error=on_error, single_cls=single_cls) for s in splits}


def save_yolo_dataset(
    splits: Mapping[str, DetectionDataset],
    out_dir: str | os.PathLike[str],
    *,
    copy_images: bool = True,
) -> Path:
    """Write datasets as an ultralytics-style folder and return the ``data.yaml`` path.

    Layout: ``out_dir/images/<split>/NNNNNN.<ext>``, ``out_dir/labels/<split>/NNNNNN.txt`` and
    ``out_dir/data.yaml`` with ``path: .``. All splits must share the same names.

    Args:
        splits: split name → dataset.
        out_dir: Target folder (created).
        copy_images: Copy the image files (``True``) or symlink them.

    Raises:
        InvalidInputError: If ``splits`` is empty or their names differ.
    """
    import yaml

    if not splits:
        raise InvalidInputError("splits: need at least one split", argument="splits")
    names = {ds.names for ds in splits.values()}
    if len(names) != 1:
        raise InvalidInputError(f"splits: class names differ: {names}", argument="splits")
    out = Path(out_dir)
    for split, ds in splits.items():
        idir, ldir = out / "images" / split, out / "labels" / split
        idir.mkdir(parents=True, exist_ok=True)
        ldir.mkdir(parents=True, exist_ok=True)
        for i, s in enumerate(ds.samples):
            dst = idir / f"{i:06d}{s.image.suffix.lower()}"
            if dst.exists() or dst.is_symlink():
                dst.unlink()
            if copy_images:
                shutil.copyfile(s.image, dst)
            else:
                dst.symlink_to(s.image.resolve())
            lines = s.yolo_lines()
            (ldir / f"{i:06d}.txt").write_text(
                "\n".join(lines) + ("\n" if lines else ""), encoding="utf-8"
            )
    cfg = {
        "path": ".",
        **{split: f"images/{split}" for split in splits},
        "names": dict(enumerate(next(iter(names)))),
    }
    yaml_path = out / "data.yaml"
    yaml_path.write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    return yaml_path


# ---------------------------------------------------------------------------------------------
# COCO
# ---------------------------------------------------------------------------------------------
def load_coco_dataset(
    annotations: str | os.PathLike[str],
    image_dir: str | os.PathLike[str] | None = None,
    *,
    on_error: OnError = "skip",
) -> DetectionDataset:
    """Load a COCO detection JSON (``images``, ``annotations`` with ``bbox=[x, y, w, h]``).

    Categories are mapped to contiguous class ids in ascending category-id order; crowd
    annotations are dropped.

    Args:
        annotations: Path to the JSON file.
        image_dir: Folder of the ``file_name`` entries (default: the JSON's folder).
        on_error: As in :func:`load_yolo_dataset`.

    Raises:
        InvalidInputError: If the file does not exist or is not COCO-shaped, with
            ``on_error="raise"`` for any bad annotation, or when no usable image remains.
    """
    on_error = _check_on_error(on_error)
    path = Path(annotations)
    if not path.is_file():
        raise InvalidInputError(f"annotations: no file at {path.resolve()}", argument="annotations")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InvalidInputError(
            f"annotations: {path} is not JSON: {exc}", argument="annotations"
        ) from exc
    if not isinstance(doc, dict) or not all(
        isinstance(doc.get(k), list) for k in ("images", "annotations", "categories")
    ):
        raise InvalidInputError(
            f"annotations: {path} needs lists 'images', 'annotations' and 'categories'",
            argument="annotations",
        )
    root = Path(image_dir) if image_dir is not None else path.parent
    cats = sorted(doc["categories"], key=lambda c: int(c["id"]))
    cat_to_cls = {int(c["id"]): i for i, c in enumerate(cats)}
    names = [str(c.get("name", c["id"])) for c in cats]
    issues: list[LabelIssue] = []
    images: dict[int, dict[str, Any]] = {}
    for im in doc["images"]:
        images[int(im["id"])] = im
    per_image: dict[int, list[tuple[int, list[float]]]] = {i: [] for i in images}
    bad_images: set[int] = set()
    for ann in doc["annotations"]:
        aid = ann.get("id")
        img_id = ann.get("image_id")
        if img_id not in images:
            issues.append(LabelIssue(path, aid, f"annotation refers to unknown image {img_id!r}"))
            continue
        if ann.get("iscrowd", 0):
            continue
        cat = ann.get("category_id")
        if cat not in cat_to_cls:
            issues.append(LabelIssue(path, aid, f"unknown category {cat!r}"))
            bad_images.add(img_id)
            continue
        bbox = ann.get("bbox")
        if (
            not isinstance(bbox, list)
            or len(bbox) != 4
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in bbox)
        ):
            issues.append(LabelIssue(path, aid, f"bbox must be 4 finite numbers, got {bbox!r}"))
            bad_images.add(img_id)
            continue
        x, y, w, h = (float(v) for v in bbox)
        W, H = images[img_id].get("width"), images[img_id].get("height")
        if w <= 0 or h <= 0:
            issues.append(LabelIssue(path, aid, f"zero or negative box size {bbox}"))
            bad_images.add(img_id)
            continue
        if W and H and (x < -1 or y < -1 or x + w > W + 1 or y + h > H + 1):
            issues.append(LabelIssue(path, aid, f"bbox {bbox} outside the {W}×{H} image"))
            bad_images.add(img_id)
            continue
        per_image[img_id].append((cat_to_cls[cat], [x, y, x + w, y + h]))
    samples: list[Sample] = []
    skipped = 0
    for img_id, im in images.items():
        file = root / str(im.get("file_name", ""))
        size = _image_size(file)
        if size is None:
            issues.append(LabelIssue(file, None, "missing or unreadable image"))
            skipped += 1
            continue
        if img_id in bad_images:
            skipped += 1
            continue
        anns = per_image[img_id]
        W, H = size
        cls = np.array([a[0] for a in anns], dtype=np.int64)
        boxes = np.array([a[1] for a in anns], dtype=np.float64).reshape(-1, 4)
        boxes = np.clip(boxes, 0, [W, H, W, H])
        samples.append(Sample(file, W, H, cls, boxes))
    ds = _finish(str(path), samples, names, issues, skipped, on_error)
    if len(ds) == 0:
        raise InvalidInputError(
            f"annotations: no usable images in {path}:\n" + ds.report.summary(),
            argument="annotations",
        )
    return ds


def save_coco_json(
    dataset: DetectionDataset,
    path: str | os.PathLike[str],
    *,
    relative_to: str | os.PathLike[str] | None = None,
) -> Path:
    """Write ``dataset`` as COCO detection JSON (category ids = class id + 1, area = w·h).

    Args:
        dataset: What to write.
        path: Output JSON file.
        relative_to: Write ``file_name`` relative to this folder (default: the JSON's folder,
            falling back to absolute paths for images outside it).
    """
    out = Path(path)
    base = Path(relative_to) if relative_to is not None else out.parent
    images: list[dict[str, Any]] = []
    anns: list[dict[str, Any]] = []
    for i, s in enumerate(dataset.samples, 1):
        try:
            name = os.path.relpath(s.image.resolve(), base.resolve())
        except ValueError:
            name = str(s.image.resolve())
        images.append({"id": i, "file_name": name, "width": s.width, "height": s.height})
        for c, (x1, y1, x2, y2) in zip(s.classes.tolist(), s.boxes.tolist(), strict=True):
            w, h = x2 - x1, y2 - y1
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": i,
                    "category_id": int(c) + 1,
                    "bbox": [x1, y1, w, h],
                    "area": w * h,
                    "iscrowd": 0,
                }
            )
    cats = [{"id": i + 1, "name": n} for i, n in enumerate(dataset.names)]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps({"images": images, "annotations": anns, "categories": cats}), encoding="utf-8"
    )
    return out


def split_dataset(
    dataset: DetectionDataset, fractions: Sequence[float], *, seed: int
) -> list[DetectionDataset]:
    """Seeded random split into parts of the given ``fractions`` (summing to 1).

    Raises:
        InvalidInputError: If the fractions are not positive or do not sum to 1.
    """
    fr = np.asarray(fractions, dtype=np.float64)
    if fr.ndim != 1 or fr.size < 1 or np.any(fr < 0) or abs(fr.sum() - 1) > 1e-6:
        raise InvalidInputError(
            f"fractions: need non-negative values summing to 1, got {list(fractions)}",
            argument="fractions",
        )
    n = len(dataset)
    perm = np.random.default_rng(seed).permutation(n)
    cuts = np.round(np.cumsum(fr) * n).astype(int)
    parts, start = [], 0
    for c in cuts:
        parts.append(dataset.subset(sorted(perm[start:c].tolist())))
        start = c
    return parts
