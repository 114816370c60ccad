"""Fixtures of the detector tests: the ultralytics reference checkpoint, loaded once."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from spotlight.detect import YoloDetector


@pytest.fixture(scope="session")
def fixture_pt(ultralytics_fixtures: Path) -> Path:
    return ultralytics_fixtures / "yolov8n_nc1.pt"


@pytest.fixture(scope="session")
def detector(fixture_pt: Path) -> YoloDetector:
    """The fixture checkpoint, fused (as ultralytics' predict() uses it)."""
    return YoloDetector.from_checkpoint(fixture_pt)


@pytest.fixture(scope="session")
def detector_unfused(fixture_pt: Path) -> YoloDetector:
    return YoloDetector.from_checkpoint(fixture_pt, fuse=False, channels_last=False)


@pytest.fixture(scope="session")
def letterbox_cases(ultralytics_fixtures: Path) -> list[dict[str, Any]]:
    cases: list[dict[str, Any]] = json.loads(
        (ultralytics_fixtures / "letterbox_case.json").read_text()
    )["cases"]
    return cases


def read_rgb(path: Path) -> np.ndarray:
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert bgr is not None, path
    return np.ascontiguousarray(bgr[..., ::-1])


def rewrite_pickle(src: Path, dst: Path, replacements: dict[bytes, bytes]) -> Path:
    """Copy a torch zip checkpoint, replacing byte strings inside its data.pkl."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename.endswith("/data.pkl"):
                for old, new in replacements.items():
                    assert old in data, old
                    data = data.replace(old, new)
            zout.writestr(info.filename, data)
    return dst


def match_one_to_one(
    got_xyxy: np.ndarray,
    got_conf: np.ndarray,
    got_cls: np.ndarray,
    ref_xyxy: np.ndarray,
    ref_conf: np.ndarray,
    ref_cls: np.ndarray,
    *,
    min_iou: float = 0.999,
    max_dconf: float = 1e-4,
) -> int:
    """Greedy one-to-one matching (same class, IoU > min_iou, |Δconf| < max_dconf); returns #matched."""
    import torch

    from spotlight.detect._nms import box_iou

    if len(got_xyxy) == 0 or len(ref_xyxy) == 0:
        return 0
    iou = box_iou(torch.as_tensor(got_xyxy).double(), torch.as_tensor(ref_xyxy).double()).numpy()
    ok = (
        (iou > min_iou)
        & (got_cls[:, None] == ref_cls[None, :])
        & (np.abs(got_conf[:, None] - ref_conf[None, :]) < max_dconf)
    )
    used = np.zeros(len(ref_xyxy), dtype=bool)
    matched = 0
    for i in range(len(got_xyxy)):
        cand = np.nonzero(ok[i] & ~used)[0]
        if cand.size:
            j = cand[np.argmax(iou[i, cand])]
            used[j] = True
            matched += 1
    return matched
