"""The authors' refinement, reproduced as the baseline (``method="paper"``)."""

from __future__ import annotations

import numpy as np

from spotlight._typing import FloatArray, ImageU8
from spotlight.bbox_refine._config import F32, RefinementResult
from spotlight.bbox_refine._maps import distance_map, line_mask
from spotlight.types import BBox

__all__: list[str] = []


def _paper_cost(D: F32, x: FloatArray, lam: float) -> float:
    x1, y1, x2, y2 = (int(v) for v in x)  # the authors truncate to int
    if x2 <= x1 or y2 <= y1:
        return 2.0 + lam  # degenerate: worse than any real box (the authors' code gives NaN)
    top = D[y1, x1 : x2 + 1]
    bottom = D[y2, x1 : x2 + 1]
    left = D[y1 : y2 + 1, x1]
    right = D[y1 : y2 + 1, x2]
    edge = (float(top.mean()) + float(bottom.mean()) + float(left.mean()) + float(right.mean())) / 4
    w, h = x2 - x1, y2 - y1
    return edge + lam * (1.0 - min(w, h) / max(w, h))


def _refine_paper(rgb: ImageU8, box: BBox, lam: float) -> RefinementResult:
    from scipy.optimize import Bounds, minimize

    h, w = rgb.shape[:2]
    mask, segs = line_mask(rgb)
    D = distance_map(mask)
    x0 = np.clip(box.xyxy(), 0, [w - 1, h - 1, w - 1, h - 1])
    res = minimize(
        lambda x: _paper_cost(D, x, lam),
        x0,
        method="nelder-mead",
        bounds=Bounds([0, 0, 0, 0], [w - 1, h - 1, w - 1, h - 1]),
        options={"xatol": 1e-8, "disp": False},
    )
    before = _paper_cost(D, x0, lam)
    after = float(res.fun)
    x1, y1, x2, y2 = (int(v) for v in res.x)
    fell_back, reason = False, ""
    if not segs.size:
        # the authors' code would optimise the squareness term alone here; the library's
        # contract (featureless input -> input box, fell_back) takes precedence
        fell_back, reason = True, "no lines"
    elif x2 <= x1 or y2 <= y1:
        fell_back, reason = True, "degenerate result"
    out = box if fell_back else BBox(float(x1), float(y1), float(x2), float(y2))
    return RefinementResult(
        box=out,
        input_box=box,
        loss_before=before,
        loss_after=before if fell_back else after,
        iterations=int(res.nit),
        fell_back=fell_back,
        reason=reason,
        method="paper",
        line_mask=mask,
        distance_map=D,
        lines=segs,
        offset=(0, 0),
        scale=1.0,
    )
