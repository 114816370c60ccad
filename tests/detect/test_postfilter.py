from __future__ import annotations

import pytest

from spotlight.detect._postfilter import (
    filter_area,
    filter_detections,
    filter_nested,
    filter_squareness,
)
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection


def _d(x1: float, y1: float, x2: float, y2: float, s: float = 0.5) -> Detection:
    return Detection(BBox(x1, y1, x2, y2), s, 0, "light_switch")


def test_squareness() -> None:
    square, thin, edge = _d(0, 0, 10, 10), _d(0, 0, 10, 30), _d(0, 0, 10, 20)
    assert filter_squareness([square, thin, edge]) == [square]  # 0.5 exactly is dropped (> 0.5)
    assert filter_squareness([square, thin, edge], min_squareness=0.3) == [square, thin, edge]
    with pytest.raises(InvalidInputError):
        filter_squareness([square], min_squareness=-1)


def test_area_vs_median() -> None:
    small = [_d(0, 0, 10, 10), _d(20, 0, 30, 10), _d(40, 0, 50, 10)]
    big = _d(0, 50, 18, 68)  # 324 > 3 * 100
    ok = _d(0, 50, 17, 67)  # 289 < 300
    assert filter_area([*small, big]) == small
    assert filter_area([*small, ok]) == [*small, ok]
    assert filter_area([]) == []


def test_nested() -> None:
    big = _d(0, 0, 100, 100)
    inner = _d(40, 40, 60, 60)  # contains big's centre (50, 50) and is smaller → dropped
    off = _d(0, 0, 20, 20)  # does not contain big's centre; big contains its centre but is larger
    assert filter_nested([big, inner, off]) == [big, off]
    assert filter_nested([inner]) == [inner]


def test_chain_uses_filtered_boxes() -> None:
    # The reference code indexed a stale area array after the area filter removed a box. Here the
    # huge box is removed first, and nesting is judged among the survivors only.
    huge = _d(0, 0, 400, 400)
    a = _d(190, 190, 210, 210)  # contains huge's centre
    b = _d(300, 300, 322, 322)
    c = _d(10, 10, 30, 30)
    d = _d(50, 10, 71, 31)
    out = filter_detections([huge, a, b, c, d])
    assert huge not in out
    assert out == [a, b, c, d]  # a survives: the box whose centre it held is gone
    # without the area filter, a is nested inside huge's centre and is dropped
    assert filter_detections([huge, a, b, c, d], area=False) == [huge, b, c, d]
    assert filter_detections([], squareness=True) == []
