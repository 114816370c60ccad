"""Swing doors and drawers in the simulator: motion type, hinge axis, lever, opening success.

Over every door and drawer of the ``apartment`` world (2 swing doors, 3 drawers), from
``--views`` (default 5) viewpoints each: a random camera in front of the front (yaw within ±35°
of its normal, 0.2–0.6 m above its centre height looking at it, doors from 2.5–3.2 m so the
whole leaf is in view, drawers from 0.8–1.5 m), rendered with the default sensor noise at
640×480. A view is kept only if the handle is in the renderer's ground truth, the whole front is
inside the image, the camera is in free space and ≥ 80 % of the front's pixels see the front
(no occlusion); otherwise another random view is drawn. Boxes: the front box is the projection
of the leaf's / drawer front's corners (:func:`spotlight.front_bbox`), the handle box the
renderer's occlusion-aware ground truth; in the ``perturbed`` condition every side of both boxes
moves by N(0, ``--box-sigma`` px) (default 2), in the ``stress`` condition by N(0,
``--stress-sigma`` px) (default 5; a door handle's box is only ≈ 4 px tall at 2.8 m).

Per case: :func:`spotlight.articulated.estimate_articulation` → type right?; for doors the angle
between the estimated and the true hinge axis (both oriented so that a positive rotation opens),
the lever error ``|l̂ − l|`` and the hinge position error at handle height; then
``opening_trajectory(angle=π/2, steps=5, include_grasp=True)`` executed in a copy of the world by
:func:`spotlight.execute_opening` (default tolerance 4 cm, and 2 cm as a stricter figure) →
the door's final angle (success ≥ 80°) or the drawer's extension (success ≥ 0.25 m of 0.3 m).
The eccentricity |e| of every case is recorded to measure the door/drawer threshold: the gap
between the largest drawer |e| and the smallest door |e|, and the type accuracy over a sweep of
thresholds.

Run: ``python benchmarks/articulated.py [--views 5] [--seed 0] [--box-sigma 2]``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_result

from spotlight import sim
from spotlight.articulated import ArticulationKind, estimate_articulation, opening_trajectory
from spotlight.errors import PoseError
from spotlight.geometry import look_at, rotation_about_axis
from spotlight.sim._articulation import front_bbox, front_corners, true_articulation
from spotlight.sim._physics import execute_opening
from spotlight.types import BBox

THRESHOLDS = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35]


def _inside_box(world: sim.World, p: np.ndarray) -> bool:
    for b in world.boxes:
        c, s = math.cos(-b.yaw), math.sin(-b.yaw)
        d = p - np.asarray(b.center)
        local = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]])
        if np.all(np.abs(local) <= np.asarray(b.size) / 2 + 0.05):
            return True
    return False


def _unoccluded(world: sim.World, aid: str, out: sim.RenderedFrame, box: BBox) -> float:
    """Share of the front's pixels whose depth is that of the front plane (± 3 cm)."""
    corners = front_corners(world, aid)
    n = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    n /= np.linalg.norm(n)
    f = out.frame
    K, T = f.intrinsics, f.T_world_camera
    u0, v0 = max(0, math.ceil(box.x1)), max(0, math.ceil(box.y1))
    u1, v1 = min(K.width - 1, math.floor(box.x2)), min(K.height - 1, math.floor(box.y2))
    vv, uu = np.mgrid[v0 : v1 + 1, u0 : u1 + 1]
    rays = np.stack([(uu - K.cx) / K.fx, (vv - K.cy) / K.fy, np.ones_like(uu, float)], -1)
    rw = rays.reshape(-1, 3) @ T.rotation.T
    o = T.translation
    s = ((corners[0] - o) @ n) / (rw @ n)
    hit = o + s[:, None] * rw
    # keep the pixels whose ray meets the front rectangle itself
    e1, e2 = corners[2] - corners[0], corners[1] - corners[0]
    a = (hit - corners[0]) @ e1 / (e1 @ e1)
    b = (hit - corners[0]) @ e2 / (e2 @ e2)
    on = (a >= 0.02) & (a <= 0.98) & (b >= 0.02) & (b <= 0.98)
    depth = f.depth[vv, uu].reshape(-1)
    good = on & (depth > 0)
    if good.sum() < 50:
        return 0.0
    ok = np.abs(depth[good] - s[good]) < 0.03 + 0.0025 * s[good] ** 2 * 3
    return float(ok.mean())


def collect_views(world: sim.World, views: int, seed: int) -> list[dict[str, Any]]:
    """Render ``views`` accepted viewpoints of every door and drawer."""
    K = sim.default_intrinsics()
    rng = np.random.default_rng(seed)
    cases = []
    ids = [d.door_id for d in world.doors] + [d.drawer_id for d in world.drawers]
    for aid in ids:
        truth = true_articulation(world, aid)
        corners = front_corners(world, aid)
        centre = corners.mean(axis=0)
        is_door = truth.kind is ArticulationKind.DOOR
        handle_id = next(h.element_id for h in world.handles if h.articulation_id == aid)
        got, tries = 0, 0
        while got < views:
            tries += 1
            if tries > 200:
                raise RuntimeError(f"could not find {views} clear views of {aid}")
            yaw = math.radians(rng.uniform(-35, 35))
            dist = rng.uniform(2.5, 3.2) if is_door else rng.uniform(0.8, 1.5)
            d = rotation_about_axis([0.0, 0.0, 1.0], yaw) @ truth.normal
            eye = centre + dist * d + np.array([0.0, 0.0, rng.uniform(0.2, 0.6)])
            if _inside_box(world, eye) or not 0.3 < eye[2] < 2.4:
                continue
            aim = centre + rng.uniform(-0.05, 0.05, 3)
            T = look_at(eye, aim)
            box = front_bbox(world, aid, T, K)
            if (
                box is None
                or box.x1 < 2
                or box.y1 < 2
                or box.x2 > K.width - 3
                or box.y2 > K.height - 3
            ):
                continue
            out = sim.render(world, T, K, rng=rng)
            tr = [t for t in out.truth if t.element_id == handle_id]
            if not tr or tr[0].pixels < 30 or _unoccluded(world, aid, out, box) < 0.8:
                continue
            cases.append(
                {
                    "id": aid,
                    "kind": truth.kind.value,
                    "truth": truth,
                    "frame": out.frame,
                    "front": box,
                    "handle": tr[0].bbox,
                    "distance": dist,
                    "yaw_deg": math.degrees(yaw),
                }
            )
            got += 1
    return cases


def _perturb(box: BBox, rng: np.random.Generator, sigma: float) -> BBox:
    d = rng.normal(0.0, sigma, 4)
    x1, y1, x2, y2 = box.x1 + d[0], box.y1 + d[1], box.x2 + d[2], box.y2 + d[3]
    return BBox(min(x1, x2 - 1), min(y1, y2 - 1), max(x2, x1 + 1), max(y2, y1 + 1))


def _hinge_position_error(est: Any, truth: Any) -> float:
    """Distance between the hinge lines at the height of the true handle, m."""
    h = truth.handle_center

    def at(art: Any) -> np.ndarray:
        a, o = art.axis, art.origin
        t = (h[2] - o[2]) / a[2] if abs(a[2]) > 1e-6 else 0.0
        return np.asarray(o + t * a)

    return float(np.linalg.norm((at(est) - at(truth))[:2]))


def evaluate(
    world: sim.World, cases: list[dict[str, Any]], sigma: float, seed: int
) -> list[dict[str, Any]]:
    rng = np.random.default_rng(seed + 1000)
    # a world that was never rendered: World.copy_world cannot deep-copy the render cache
    pristine = sim.World.from_json(world.to_json())
    rows = []
    for c in cases:
        front, handle = c["front"], c["handle"]
        if sigma > 0:
            front, handle = _perturb(front, rng, sigma), _perturb(handle, rng, sigma)
        truth = c["truth"]
        row: dict[str, Any] = {"id": c["id"], "kind": c["kind"], "yaw_deg": c["yaw_deg"]}
        t0 = time.perf_counter()
        try:
            est = estimate_articulation(c["frame"], front, handle)
        except PoseError as exc:
            row.update(ok=False, error=str(exc), type_right=False)
            rows.append(row)
            continue
        row["estimate_ms"] = 1000 * (time.perf_counter() - t0)
        row["ok"] = True
        row["type_right"] = est.kind is truth.kind
        row["eccentricity"] = est.quality.eccentricity
        row["handle_err_cm"] = 100 * float(np.linalg.norm(est.handle_center - truth.handle_center))
        if truth.kind is ArticulationKind.DOOR and est.kind is ArticulationKind.DOOR:
            cosang = float(np.clip(est.axis @ truth.axis, -1.0, 1.0))
            row["axis_err_deg"] = math.degrees(math.acos(cosang))
            row["lever_err_cm"] = 100 * abs(est.lever - truth.lever)
            row["hinge_pos_err_cm"] = 100 * _hinge_position_error(est, truth)
        elif truth.kind is ArticulationKind.DRAWER and est.kind is ArticulationKind.DRAWER:
            cosang = float(np.clip(est.axis @ truth.axis, -1.0, 1.0))
            row["axis_err_deg"] = math.degrees(math.acos(cosang))
        waypoints = opening_trajectory(est, angle=math.pi / 2, steps=5, include_grasp=True)
        for tol, key in ((0.04, ""), (0.02, "_2cm")):
            w = pristine.copy_world()
            res = execute_opening(w, waypoints, tolerance=tol)
            opened = res.end_state - res.start_state if res.articulation_id == c["id"] else 0.0
            if truth.kind is ArticulationKind.DOOR:
                row[f"opened_deg{key}"] = math.degrees(opened)
                row[f"open_success{key}"] = math.degrees(opened) >= 80.0
            else:
                row[f"opened_m{key}"] = opened
                row[f"open_success{key}"] = opened >= 0.25
            row[f"status{key}"] = res.outcome.status.value
            if not key:
                row["max_dev_cm"] = 100 * res.max_deviation
                row["reason"] = res.outcome.reason
        rows.append(row)
    return rows


def _median(rows: list[dict[str, Any]], key: str) -> float | None:
    vals = [r[key] for r in rows if key in r]
    return statistics.median(vals) if vals else None


def _p95(rows: list[dict[str, Any]], key: str) -> float | None:
    vals = [r[key] for r in rows if key in r]
    return float(np.percentile(vals, 95)) if vals else None


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    doors = [r for r in rows if r["kind"] == "door"]
    drawers = [r for r in rows if r["kind"] == "drawer"]
    return {
        "cases": len(rows),
        "estimate_failures": sum(not r["ok"] for r in rows),
        "type_accuracy": sum(r["type_right"] for r in rows) / len(rows),
        "door_axis_err_deg_median": _median(doors, "axis_err_deg"),
        "door_axis_err_deg_p95": _p95(doors, "axis_err_deg"),
        "lever_err_cm_median": _median(doors, "lever_err_cm"),
        "lever_err_cm_p95": _p95(doors, "lever_err_cm"),
        "hinge_pos_err_cm_median": _median(doors, "hinge_pos_err_cm"),
        "handle_err_cm_median": _median(rows, "handle_err_cm"),
        "drawer_axis_err_deg_median": _median(drawers, "axis_err_deg"),
        "door_open_rate": sum(r.get("open_success", False) for r in doors) / max(1, len(doors)),
        "door_open_rate_2cm": sum(r.get("open_success_2cm", False) for r in doors)
        / max(1, len(doors)),
        "door_opened_deg_median": _median(doors, "opened_deg"),
        "drawer_open_rate": sum(r.get("open_success", False) for r in drawers)
        / max(1, len(drawers)),
        "door_max_dev_cm_median": _median(doors, "max_dev_cm"),
        "door_max_dev_cm_max": max(
            (r["max_dev_cm"] for r in doors if "max_dev_cm" in r), default=None
        ),
        "estimate_ms_median": _median(rows, "estimate_ms"),
    }


def eccentricity_study(rows: list[dict[str, Any]]) -> dict[str, Any]:
    door_e = [abs(r["eccentricity"]) for r in rows if r["kind"] == "door" and "eccentricity" in r]
    drawer_e = [
        abs(r["eccentricity"]) for r in rows if r["kind"] == "drawer" and "eccentricity" in r
    ]
    sweep = []
    for thr in THRESHOLDS:
        right = sum(e > thr for e in door_e) + sum(e <= thr for e in drawer_e)
        sweep.append(
            {"threshold": thr, "type_accuracy": right / max(1, len(door_e) + len(drawer_e))}
        )
    lo, hi = max(drawer_e, default=0.0), min(door_e, default=0.5)
    return {
        "door_abs_ecc_min": hi,
        "door_abs_ecc_median": statistics.median(door_e) if door_e else None,
        "drawer_abs_ecc_max": lo,
        "drawer_abs_ecc_median": statistics.median(drawer_e) if drawer_e else None,
        "separating_gap": [lo, hi],
        "gap_midpoint": (lo + hi) / 2,
        "sweep": sweep,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=5, help="viewpoints per door/drawer")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--box-sigma", type=float, default=2.0, help="box side noise, px")
    ap.add_argument(
        "--stress-sigma", type=float, default=5.0, help="box side noise of the stress condition"
    )
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"load average (1 min) at start: {load:.2f} on {os.cpu_count()} CPUs")
    world = sim.make_world("apartment")
    t0 = time.perf_counter()
    cases = collect_views(world, args.views, args.seed)
    render_s = time.perf_counter() - t0
    print(f"rendered {len(cases)} accepted views in {render_s:.1f} s")
    figures: dict[str, Any] = {
        "loadavg_1m_at_start": load,
        "world": "apartment",
        "views_per_front": args.views,
        "seed": args.seed,
        "box_sigma_px": args.box_sigma,
        "stress_sigma_px": args.stress_sigma,
        "render_s": render_s,
        "targets": {
            "type_accuracy": ">= 0.95",
            "door_axis_err_deg_median": "<= 3",
            "lever_err_cm_median": "<= 2",
            "door_open_rate": ">= 0.90 (>= 80 deg)",
        },
    }
    summary_rows = []
    conditions = (
        ("ground-truth boxes", 0.0),
        ("perturbed boxes", args.box_sigma),
        ("stress boxes", args.stress_sigma),
    )
    for cond, sigma in conditions:
        rows = evaluate(world, cases, sigma, args.seed)
        summ = summarise(rows)
        ecc = eccentricity_study(rows)
        figures[cond.replace(" ", "_").replace("-", "_")] = {
            "summary": summ,
            "eccentricity": ecc,
            "cases": rows,
        }
        summary_rows.append({"condition": f"{cond} ({sigma:g} px)", **summ})
        print_table(
            [
                {
                    k: r.get(k)
                    for k in (
                        "id",
                        "yaw_deg",
                        "type_right",
                        "eccentricity",
                        "axis_err_deg",
                        "lever_err_cm",
                        "opened_deg",
                        "opened_m",
                        "max_dev_cm",
                        "status",
                    )
                }
                for r in rows
            ],
            title=f"per case ({cond})",
        )
        print_table(ecc["sweep"], title=f"eccentricity threshold sweep ({cond})")
        print(
            f"|e| doors ≥ {ecc['door_abs_ecc_min']:.3f}, drawers ≤ {ecc['drawer_abs_ecc_max']:.3f}"
        )
    keys = [
        "condition",
        "type_accuracy",
        "door_axis_err_deg_median",
        "lever_err_cm_median",
        "door_open_rate",
        "door_open_rate_2cm",
        "drawer_open_rate",
        "door_max_dev_cm_median",
    ]
    print_table([{k: r[k] for k in keys} for r in summary_rows], title="summary")
    path = write_result("articulated", figures)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
