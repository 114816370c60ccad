"""Box refinement on inputs the project did not render: an independent generator and real photos.

Sets (each box perturbed exactly as ``benchmarks/bbox_refine.py`` does: every side shifted by
N(0, σ), σ = 8 % of the box's width or height, seeded per box):

  * ``gen-tune``: ``spotlight.testing.switch_image`` seeds 0–299 (the refinement's settings
    were chosen on these);
  * ``gen-report``: seeds 100000–100299 (never looked at while tuning);
  * ``real-train``: the labelled boxes of the 50 training photos of
    ``../shared/datasets/switch_detection`` (tuned on);
  * ``real-held``: the boxes of the 12 held-out photos listed in docs/model-card.md (never
    tuned on);
  * ``sim``: ``spotlight.sim`` renders (the old benchmark's set, seed 0, not tuned on here),
    to check that the project's own renders do not fall.

Run: ``python benchmarks/bbox_refine_outside.py [--n-gen 300] [--n-sim 160] [--only SET ...]
[--set FIELD=VALUE ...]`` (``--set`` overrides RefineConfig fields, for tuning runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_result

from bbox_refine import REAL, WORSE, Case, group_stats, perturb, sim_cases
from spotlight.bbox_refine import RefineConfig, refine_bbox
from spotlight.testing import switch_image
from spotlight.types import BBox

HELD_OUT = frozenset(
    ["204", "218", "25", "316", "318", "34", "412", "420", "5", "56", "71", "82"]
)  # docs/model-card.md: split_dataset(ds, (0.8, 0.2), seed=0)
GEN_TUNE_SEED0 = 0
GEN_REPORT_SEED0 = 100_000


def gen_cases(n: int, seed0: int) -> list[Case]:
    cases = []
    for s in range(seed0, seed0 + n):
        rgb, box, aff = switch_image(seed=s)
        cases.append(Case(rgb, box, aff.switch_type))
    return cases


def real_split(held: bool) -> list[Case]:
    """Real boxes of the held-out (``held``) or the training photos."""
    import cv2

    cases = []
    for img_path in sorted((REAL / "images").glob("*.jpg")):
        if (img_path.stem in HELD_OUT) != held:
            continue
        rgb = cv2.cvtColor(cv2.imread(str(img_path)), cv2.COLOR_BGR2RGB)
        h, w = rgb.shape[:2]
        for line in (REAL / "labels" / f"{img_path.stem}.txt").read_text().splitlines():
            if line.strip():
                cls, *vals = line.split()
                box = BBox.from_yolo([float(v) for v in vals], w, h).clip(w, h)
                cases.append(Case(rgb, box, f"class {cls}"))
    return cases


def evaluate(cases: list[Case], boxes: list[BBox], cfg: RefineConfig) -> dict[str, Any]:
    before, after, times, fell = [], [], [], 0
    for case, box in zip(cases, boxes, strict=True):
        t0 = time.perf_counter()
        res = refine_bbox(case.image, box, config=cfg)
        times.append((time.perf_counter() - t0) * 1e3)
        before.append(case.truth.iou(res.input_box))
        after.append(case.truth.iou(res.box))
        fell += res.fell_back
    b, a = np.array(before), np.array(after)
    groups = group_stats(cases, b, a)
    return {
        "n": len(cases),
        "iou_before": float(b.mean()),
        "iou_after": float(a.mean()),
        "gain": float(a.mean() - b.mean()),
        "worse": float(np.mean(a < b - WORSE)),
        "better": float(np.mean(a > b + WORSE)),
        "fell_back": fell / max(len(cases), 1),
        "median_ms": float(np.median(times)),
        "groups": groups,
    }


def best_of(cases: list[Case], boxes: list[BBox], cfg: RefineConfig, repeats: int = 3) -> float:
    """Median over boxes of the best of ``repeats`` back-to-back calls (wall ms)."""
    per = []
    for case, box in zip(cases, boxes, strict=True):
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            refine_bbox(case.image, box, config=cfg)
            walls.append((time.perf_counter() - t0) * 1e3)
        per.append(min(walls))
    return float(np.median(per))


def _value(v: str) -> Any:
    try:
        return json.loads(v)
    except json.JSONDecodeError:
        return v


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-gen", type=int, default=300)
    parser.add_argument("--n-sim", type=int, default=160)
    parser.add_argument("--seed", type=int, default=0, help="perturbation seed")
    parser.add_argument("--only", nargs="*", default=None, help="sets to run")
    parser.add_argument("--set", nargs="*", default=[], help="RefineConfig FIELD=VALUE")
    parser.add_argument(
        "--baseline", action="store_true", help="also run the default (distance) method"
    )
    parser.add_argument("--ablation", action="store_true", help="also each gate switched off")
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--out", default="bbox_refine_outside", help="results/<OUT>.json")
    args = parser.parse_args(argv)
    overrides = {k: _value(v) for k, _, v in (s.partition("=") for s in args.set)}
    load = os.getloadavg()[0]
    makers = {
        "gen-tune": lambda: gen_cases(args.n_gen, GEN_TUNE_SEED0),
        "gen-report": lambda: gen_cases(args.n_gen, GEN_REPORT_SEED0),
        "real-train": lambda: real_split(False),
        "real-held": lambda: real_split(True),
        "sim": lambda: sim_cases(args.n_sim, 0),  # seed 0: the set bbox_refine.py reports on
    }
    names = args.only or list(makers)
    configs = {"edges": RefineConfig(**{"method": "edges", **overrides})}
    if args.baseline:
        configs["distance (the default)"] = RefineConfig()
    if args.ablation:
        configs.update(
            {k: RefineConfig(**{"method": "edges", **overrides, **v}) for k, v in ABLATIONS.items()}
        )
    figures: dict[str, Any] = {"loadavg_at_start": load, "overrides": overrides, "results": {}}
    rows = []
    for name in names:
        cases = makers[name]()
        boxes = [
            perturb(c.truth, np.random.default_rng([args.seed, i])) for i, c in enumerate(cases)
        ]
        for cname, cfg in configs.items():
            row = evaluate(cases, boxes, cfg)
            figures["results"].setdefault(name, {})[cname] = row
            rows.append(
                {"set": name, "config": cname, **{k: v for k, v in row.items() if k != "groups"}}
            )
        if name == "gen-report":
            k = min(100, len(cases))
            figures["gen_report_best_of_3_median_ms"] = best_of(
                cases[:k], boxes[:k], configs["edges"]
            )
    print_table(rows, title=f"bbox refinement outside the project's renders (load {load:.2f})")
    res = figures["results"]
    targets: dict[str, bool] = {}
    if "gen-report" in res:
        targets["gen_report_iou>=0.90"] = res["gen-report"]["edges"]["iou_after"] >= 0.90
        targets["best_of_3_median_ms<=3"] = figures["gen_report_best_of_3_median_ms"] <= 3.0
    if "real-held" in res:
        d = res["real-held"]["edges"]
        targets["real_held_gain>=0.05"] = d["gain"] >= 0.05
        targets["real_held_worse<=5%"] = d["worse"] <= 0.05
        targets["real_held_not_worse_on_average"] = d["gain"] >= 0.0
    figures["targets"] = targets
    if targets:
        print_table([{"target": k, "met": v} for k, v in targets.items()])
    if "gen_report_best_of_3_median_ms" in figures:
        print(
            f"gen-report best-of-3 median ms/box: {figures['gen_report_best_of_3_median_ms']:.2f}"
        )
    if not args.no_write:
        print(f"wrote {write_result(args.out, figures)}")
    return 0


#: Each switches one gate of the edge-line step off (or changes one choice).
ABLATIONS: dict[str, dict[str, Any]] = {
    "edge lines only (second='none')": {"second": "none"},
    "edge lines only, 2 sides suffice": {"second": "none", "edge_sides": 2},
    "no ambiguity gate": {"ambiguity": 0.0},
    "no casing test": {"casing_tol": 0.0},
    "no agreement gate": {"agree": 0.0},
    "1 pass": {"passes": 1},
}

if __name__ == "__main__":
    raise SystemExit(main())
