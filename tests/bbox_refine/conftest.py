"""Small drawn switch plates (cv2) for the refinement tests."""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
import pytest

from spotlight.types import BBox

PlateFactory = Callable[..., tuple[np.ndarray, BBox]]


def draw_plate(
    *,
    size: tuple[int, int] = (240, 320),
    plate: tuple[int, int, int, int] = (100, 60, 200, 160),
    background: int = 90,
    plate_value: int = 225,
    inner: bool = True,
    angle_deg: float = 0.0,
    noise: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, BBox]:
    """An RGB image with a bright plate (pixels x1..x2-1, y1..y2-1) and its pixel-extent box.

    ``inner`` draws a darker rocker outline inside the plate (an inner structure that should
    not attract the box); ``angle_deg`` rotates the plate about its centre.
    """
    h, w = size
    x1, y1, x2, y2 = plate
    img = np.full((h, w), background, np.float32)
    poly = np.array([[x1, y1], [x2, y1], [x2, y2], [x1, y2]], np.float64) - 0.5
    c = poly.mean(axis=0)
    a = np.radians(angle_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    poly = (poly - c) @ R.T + c
    cv2.fillPoly(img, [np.round(poly * 16).astype(np.int32)], plate_value, cv2.LINE_AA, 4)
    if inner:
        iw, ih = (x2 - x1) // 4, (y2 - y1) // 4
        cv2.rectangle(img, (x1 + iw, y1 + ih), (x2 - iw, y2 - ih), plate_value - 70, 2)
    if noise > 0:
        img += np.random.default_rng(seed).normal(0.0, noise, img.shape).astype(np.float32)
    rgb = np.repeat(np.clip(img, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)
    box = BBox(
        float(poly[:, 0].min()),
        float(poly[:, 1].min()),
        float(poly[:, 0].max()),
        float(poly[:, 1].max()),
    )
    return rgb, box


@pytest.fixture
def plate() -> PlateFactory:
    """Factory: ``plate(**kwargs) -> (rgb, truth_box)``; see :func:`draw_plate`."""
    return draw_plate
