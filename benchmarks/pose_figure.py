"""Write docs/img/pose_protruding.png: why one RANSAC plane slices a proud plate, and the fix.

Panels: (a) a side view of the points of one frame of ``benchmarks/_plates.py`` (a plate 10 mm
proud, box sides moved ±15 %; seed 3 of the issue-case test) with the single RANSAC plane and
the parallel layers; (b) the points' offsets along each normal; (c) single- and multi-view
normal errors from ``benchmarks/results/pose_protruding.json`` (run ``pose_protruding.py``
first).

Run: ``python benchmarks/pose_figure.py``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import _plates as plates  # noqa: E402

from spotlight.geometry import orthonormal_basis  # noqa: E402
from spotlight.pose import PoseConfig, estimate_pose  # noqa: E402

OUT = HERE.parent / "docs" / "img" / "pose_protruding.png"


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(3)
    plate = replace(plates.sample_plate(rng, kind="plate"), protrusion=0.01)
    T = plates.sample_camera(plate, rng, distance=(0.4, 1.0))
    frame, box = plates.render(plate, T, plates.intrinsics(), rng)
    box = plates.perturb_box(box, rng)
    old = estimate_pose(frame, box, config=PoseConfig(max_layers=0, center_mode="surface"))
    new = estimate_pose(frame, box)
    pts = frame.points(bbox=box.expand(1.5), stride=2).points_world
    lat, _ver, n = orthonormal_basis(plate.normal)
    tilt_dir = old.pose.normal - (old.pose.normal @ n) * n  # the section the slice tilts in
    if np.linalg.norm(tilt_dir) > 1e-9:
        lat = tilt_dir / np.linalg.norm(tilt_dir)
    o = plate.wall_point
    x = (pts - o) @ lat
    z = (pts - o) @ n

    def tilt(normal: np.ndarray) -> float:
        return float(np.degrees(np.arccos(np.clip(normal @ plate.normal, -1, 1))))

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    ax[0].scatter(1e3 * x, 1e3 * z, s=1, c="0.5", alpha=0.4)
    xs = np.linspace(x.min(), x.max(), 2)
    for est, colour, label in ((old, "tab:red", "one RANSAC plane"), (new, "tab:blue", "layers")):
        nrm = est.pose.normal
        # the plane through the estimate's centre, in the (lateral, normal) section
        slope = -(nrm @ lat) / (nrm @ n)
        c = est.pose.center - o
        zc = c @ n + slope * (xs - c @ lat)
        ax[0].plot(1e3 * xs, 1e3 * zc, colour, lw=2, label=f"{label}: {tilt(nrm):.1f}° off")
    ax[0].set_xlabel("along the wall, in the direction of the slice's tilt (mm)")
    ax[0].set_ylabel("out of the wall (mm)")
    ax[0].set_title("(a) side view: plate 10 mm proud, box ±15 %")
    ax[0].legend(loc="upper right", fontsize=8)
    bins = np.arange(-25, 35, 1.0)
    for est, colour, label in (
        (old, "tab:red", "RANSAC normal"),
        (new, "tab:blue", "layer normal"),
    ):
        s = (pts - o) @ est.pose.normal
        ax[1].hist(1e3 * (s - np.median(s)), bins=bins, color=colour, alpha=0.5, label=label)
    ax[1].set_xlabel("offset along the normal (mm)")
    ax[1].set_ylabel("points")
    ax[1].set_title("(b) offsets: a slice smears, the true normal gives 2 peaks")
    ax[1].legend(fontsize=8)
    res = HERE / "results" / "pose_protruding.json"
    if res.exists():
        rows = json.loads(res.read_text())["figures"]["views"]["rows"]
        for fit, colour in (("old", "tab:red"), ("new", "tab:blue")):
            for method, style in (("mean", "--"), ("robust", "-")):
                r = sorted(
                    (x for x in rows if x["fit"] == fit and x["method"] == method),
                    key=lambda x: x["views"],
                )
                ax[2].plot(
                    [x["views"] for x in r],
                    [x["normal_med_deg"] for x in r],
                    style,
                    color=colour,
                    marker="o",
                    label=f"{fit} fit, {method}",
                )
        ax[2].set_xticks([1, 2, 4])
        ax[2].set_xlabel("views averaged")
        ax[2].set_ylabel("median normal error (°)")
        ax[2].set_ylim(bottom=0)
        ax[2].set_title("(c) averaging views (report seeds)")
        ax[2].legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
