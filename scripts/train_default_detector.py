"""Reproduce the packaged default light-switch detector (``spotlight/detect/weights/default``).

Usage::

    python scripts/train_default_detector.py --work runs/default           # data + train + eval
    python scripts/train_default_detector.py --work runs/default --stage eval   # eval + package only

Stages: ``data`` renders the synthetic sets with ``spotlight.sim.write_yolo_dataset``: seed 0 at
320 px for the first two stages and seed 0 at 640 px (a switch is labelled from 80 visible
pixels, the same angular threshold as 20 at 320), both walls only (``shelf_fraction=0``); and
for the shelves stages two sets of 4,000 640 px renders (seeds 1 and 2, two views per scene, a
quarter of the scenes cube shelves like the test rig: the writer's default ``shelf_fraction``),
joined in ``simshelf/data.yaml`` — its test split (800 images of 400 scenes) is the synthetic test
split the model card reports first — and a hard-negative set ``simneg`` (4,000 more such
renders, seed 3, with 3–8 look-alikes per scene instead of 0–3). Within each set the scenes of
one split never appear in another. It also makes a seeded 80/20 split of the real photos in
``../shared/datasets/switch_detection`` (both classes collapsed into one ``switch`` class).
``train`` trains a from-scratch YOLOv8 (width 0.125, depth 0.33) on synthetic train + the real
train split (oversampled ×4), selecting on synthetic val; ``polish`` continues without mosaic;
``shelves`` continues from ``polish`` on 320 px crops of the shelf sets' 640 px renders (small,
distant switches keep their pixels), validating at 640; ``shelves2`` continues once more at half
the rate; ``negatives`` continues on those crops plus the hard-negative set's and ``negatives2``
to ``negatives5`` four times more (the last restarting at a higher rate). ``eval`` scores
``PACKAGED``'s ``best.safetensors`` on the synthetic test splits and the held-out real photos
and copies the weights + metrics into the package. ``all`` runs the stages the packaged model
came through. Not packaged, run only when asked for (``--stage native`` …): ``native`` and
``refine`` (stage 2 continued on crops of the walls-only 640 px set) and ``yolov8n`` (a
full-width YOLOv8n from scratch on those crops) score higher than stage 2 on the synthetic test
split but find fewer of the test rig's switches from 2 m.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import shutil
import time
from pathlib import Path
from typing import Any

import torch
import yaml

from spotlight.detect import YoloDetector
from spotlight.detect._model import build_model
from spotlight.detect.train import TrainConfig, load_yolo_dataset, split_dataset, train
from spotlight.detect.train._dataset import save_yolo_dataset
from spotlight.detect.train._evaluate import evaluate

logger = logging.getLogger("train_default_detector")
REPO = Path(__file__).resolve().parents[1]
REAL = (
    Path(os.environ.get("SPOTLIGHT_SHARED", REPO.parent / "shared"))
    / "datasets"
    / "switch_detection"
)
WEIGHTS = REPO / "src" / "spotlight" / "detect" / "weights"

# third stage: native-resolution crops of the 640 px renders, validated (and used) at 640
_NATIVE = {
    "epochs": 30,
    "imgsz": 320,
    "load_size": 640,
    "val_imgsz": 640,
    "batch": 16,
    "seed": 2,
    "lr": 0.001,
    "optimizer": "AdamW",
    "warmup_epochs": 0.0,
    "mosaic": 0.0,
    "scale": 0.5,
    "val_every": 2,
    "max_val_images": 100,
    "num_threads": 1,
    "time_limit_s": 5400.0,
}

# the shelves and negatives stages: validated on 200 images, 2 threads (quiet machine)
_SHELVES = {**_NATIVE, "max_val_images": 200, "num_threads": 2}

RECIPE = {
    "sim_images": 1600,
    "sim_imgsz": 320,
    "sim640_min_pixels": 80,
    # the set of the ``shelves`` stage: many scenes of two views each, some on cube shelves
    "simshelf": {
        "n_images": 4000,  # per seed
        "imgsz": 640,
        "min_pixels": 80,
        "views_per_scene": 2,
        "shelf_fraction": 0.25,
    },
    "simshelf_seeds": (1, 2),  # two sets rendered side by side; "simshelf" joins their splits
    # hard negatives: the shelf set's scenes with 3-8 look-alikes each instead of 0-3 (the
    # remaining errors were mostly sockets, vents, frames and thermostats boxed as switches)
    "simneg": {
        "n_images": 4000,
        "imgsz": 640,
        "min_pixels": 80,
        "views_per_scene": 2,
        "shelf_fraction": 0.25,
        "n_distractors": (3, 8),
    },
    "simneg_seed": 3,
    "sim_seed": 0,
    "real_split": (0.8, 0.2),
    "real_seed": 0,
    "real_oversample": 4,
    "width": 0.125,
    "depth": 0.33,
    "train": {
        "epochs": 13,
        "imgsz": 320,
        "batch": 16,
        "seed": 0,
        "close_mosaic": 2,
        "val_every": 3,
        "max_val_images": 100,
        "num_threads": 1,
        "time_limit_s": 3000.0,
    },
    # second stage: continue from stage 1's best without mosaic (small switches stay large)
    "polish": {
        "epochs": 5,
        "imgsz": 320,
        "batch": 16,
        "seed": 1,
        "lr": 0.0008,
        "optimizer": "AdamW",
        "warmup_epochs": 0.0,
        "mosaic": 0.0,
        "scale": 0.3,
        "val_every": 5,
        "max_val_images": 100,
        "num_threads": 1,
        "time_limit_s": 1080.0,
    },
    "native": _NATIVE,
    # an alternative, not packaged: full YOLOv8n width (3.0 M parameters) from scratch on the 640 px
    # renders' crops, 2 threads (quiet machine: ~90 s per epoch)
    "yolov8n": {
        **_NATIVE,
        "epochs": 34,
        "seed": 0,
        "lr": None,
        "optimizer": "auto",
        "warmup_epochs": 2.0,
        "val_every": 4,
        "num_threads": 2,
        "time_limit_s": 4200.0,
    },
    # continues the packaged stage 2 on crops of 6,400 renders of 3,200 scenes (a quarter of them
    # cube shelves like the test rig), validating at 640 (2 threads, quiet machine)
    "shelves": {
        **_SHELVES,
        "epochs": 15,
        "seed": 4,
        "val_every": 3,
        "time_limit_s": 5400.0,
    },
    # ... and once more from its best at half the rate
    "shelves2": {
        **_SHELVES,
        "epochs": 10,
        "seed": 5,
        "lr": 0.0005,
        "val_every": 2,
        "time_limit_s": 3000.0,
    },
    # continues shelves2 on its crops plus the hard-negative set's, at its rate
    "negatives": {
        **_SHELVES,
        "epochs": 8,
        "seed": 6,
        "lr": 0.0005,
        "val_every": 2,
        "time_limit_s": 3600.0,
    },
    # ... and once more from its best at a lower rate
    "negatives2": {
        **_SHELVES,
        "epochs": 8,
        "seed": 7,
        "lr": 0.0003,
        "val_every": 2,
        "time_limit_s": 3600.0,
    },
    # ... and a longer third pass over the same crops (val mAP50 still rose at negatives2's end)
    "negatives3": {
        **_SHELVES,
        "epochs": 20,
        "seed": 8,
        "lr": 0.00025,
        "val_every": 4,
        "time_limit_s": 7200.0,
    },
    # ... and a short fourth pass at a lower rate
    "negatives4": {
        **_SHELVES,
        "epochs": 8,
        "seed": 9,
        "lr": 0.00015,
        "val_every": 4,
        "time_limit_s": 2600.0,
    },
    # ... and a fifth, longer pass restarting at a higher rate (the model underfits: mAP50 on
    # its own training renders is within 0.01 of val)
    "negatives5": {
        **_SHELVES,
        "epochs": 16,
        "seed": 10,
        "lr": 0.0002,
        "val_every": 4,
        "time_limit_s": 5400.0,
    },
    # fourth stage: the same crops, 4x more (unaccumulated) optimizer steps at a lower rate
    "refine": {
        **_NATIVE,
        "epochs": 12,
        "nbs": 16,
        "seed": 3,
        "lr": 0.0004,
        "time_limit_s": 2100.0,
    },
}


def stage_data(work: Path) -> Path:
    """Render the synthetic set, split the real photos, write ``mixed.yaml``."""
    from spotlight.sim import write_yolo_dataset

    sim_yaml = work / "sim" / "data.yaml"
    if not sim_yaml.is_file():
        write_yolo_dataset(
            work / "sim",
            RECIPE["sim_images"],
            seed=RECIPE["sim_seed"],
            imgsz=RECIPE["sim_imgsz"],
            shelf_fraction=0.0,
        )
    if not (work / "sim640" / "data.yaml").is_file():
        write_yolo_dataset(
            work / "sim640",
            RECIPE["sim_images"],
            seed=RECIPE["sim_seed"],
            imgsz=640,
            min_pixels=RECIPE["sim640_min_pixels"],
            shelf_fraction=0.0,
        )
    shelf_sets = [f"simshelf{seed}" for seed in RECIPE["simshelf_seeds"]]
    for name, seed in zip(shelf_sets, RECIPE["simshelf_seeds"], strict=True):
        if not (work / name / "data.yaml").is_file():
            write_yolo_dataset(work / name, seed=seed, **RECIPE["simshelf"])
    if not (work / "simneg" / "data.yaml").is_file():
        write_yolo_dataset(work / "simneg", seed=RECIPE["simneg_seed"], **RECIPE["simneg"])
    joined = {"path": str(work.resolve())}
    joined |= {
        part: [f"{n}/images/{part}" for n in shelf_sets] for part in ("train", "val", "test")
    }
    (work / "simshelf").mkdir(exist_ok=True)
    (work / "simshelf" / "data.yaml").write_text(
        yaml.safe_dump({**joined, "names": {0: "switch"}}, sort_keys=False)
    )
    real = load_yolo_dataset(REAL / "data.yaml", "train", single_cls=True)
    real_train, real_test = split_dataset(real, RECIPE["real_split"], seed=RECIPE["real_seed"])
    real_yaml = save_yolo_dataset({"train": real_train, "test": real_test}, work / "real")
    (work / "real" / "split.json").write_text(
        json.dumps(
            {
                "train": [s.image.name for s in real_train.samples],
                "test": [s.image.name for s in real_test.samples],
            },
            indent=1,
        )
    )
    lst = work / "real" / "train_oversampled.txt"
    lines = sorted(
        str(p.relative_to(lst.parent)) for p in (work / "real" / "images" / "train").iterdir()
    )
    lst.write_text("\n".join(lines * RECIPE["real_oversample"]) + "\n")
    for sim, train_dirs, val in (
        ("sim", ["sim/images/train"], "sim/images/val"),
        ("sim640", ["sim640/images/train"], "sim640/images/val"),
        ("simshelf", joined["train"], joined["val"][0]),  # select on the seed-1 set's val
        ("simneg", [*joined["train"], "simneg/images/train"], joined["val"][0]),
    ):
        mixed = {
            "path": str(work.resolve()),
            "train": [*train_dirs, "real/train_oversampled.txt"],
            "val": val,
            "names": {0: "switch"},
        }
        y = work / f"mixed{sim[3:]}.yaml"
        y.write_text(yaml.safe_dump(mixed, sort_keys=False))
    logger.info("data ready: %s, %s", work / "mixed.yaml", real_yaml)
    return work / "mixed.yaml"


def stage_train(work: Path) -> Path:
    """Train (resuming if interrupted); returns ``best.safetensors``."""
    torch.manual_seed(0)
    model = build_model("n", nc=1, width=RECIPE["width"], depth=RECIPE["depth"])
    cfg = TrainConfig(**RECIPE["train"])
    r = train(work / "mixed.yaml", cfg, model=model, out_dir=work / "run", resume=True)
    logger.info(
        "trained %d epochs in %.0f s, best fitness %.4f", r.epochs_done, r.seconds, r.best_fitness
    )
    return r.best


def stage_yolov8n(work: Path) -> Path:
    """The full-width YOLOv8n alternative (not packaged: see the model card)."""
    torch.manual_seed(0)
    cfg = TrainConfig(**RECIPE["yolov8n"])
    model = build_model("n", nc=1)
    r = train(work / "mixed640.yaml", cfg, model=model, out_dir=work / "run_n", resume=True)
    logger.info("yolov8n: %d epochs in %.0f s", r.epochs_done, r.seconds)
    return r.best


#: The stages after ``train``: (recipe key, starting run, run folder, data yaml).
CHAIN = (
    ("polish", "run", "run_polish", "mixed.yaml"),
    ("native", "run_polish", "run_native", "mixed640.yaml"),
    ("refine", "run_native", "run_refine", "mixed640.yaml"),
    ("shelves", "run_polish", "run_shelves", "mixedshelf.yaml"),
    ("shelves2", "run_shelves", "run_shelves2", "mixedshelf.yaml"),
    ("negatives", "run_shelves2", "run_negatives", "mixedneg.yaml"),
    ("negatives2", "run_negatives", "run_negatives2", "mixedneg.yaml"),
    ("negatives3", "run_negatives2", "run_negatives3", "mixedneg.yaml"),
    ("negatives4", "run_negatives3", "run_negatives4", "mixedneg.yaml"),
    ("negatives5", "run_negatives4", "run_negatives5", "mixedneg.yaml"),
)


def _lineage(run: str) -> list[str]:
    """``run`` and the run folders it continued from, stage 1's ``"run"`` first."""
    out = [run]
    while out[0] != "run":
        out.insert(0, next(c[1] for c in CHAIN if c[2] == out[0]))
    return out


def stage_continue(work: Path, key: str) -> Path:
    """Continue from the previous stage's best (resuming if interrupted); returns this stage's best."""
    _, start, run, data = next(c for c in CHAIN if c[0] == key)
    r = train(
        work / data,
        TrainConfig(**RECIPE[key]),
        model=work / start / "best.safetensors",
        out_dir=work / run,
        resume=True,
    )
    logger.info("%s: %d epochs in %.0f s", key, r.epochs_done, r.seconds)
    return r.best


#: The run whose best is packaged (stages 1, 2, shelves, shelves2, negatives, negatives2–5).
#: Stages 3–4 (native, refine) scored higher on the synthetic test split than stage 2 but found
#: fewer of the test rig's switches from 2 m (see the model card); the shelves stages do better
#: on both.
PACKAGED = "run_negatives5"


#: The test splits ``eval`` scores: result key → (dataset folder, imgsz).
SCORED_SPLITS = {
    "synthetic_test": ("sim", 320),
    "synthetic_test_640": ("sim640", 640),
    "synthetic_test_shelf": ("simshelf", 640),
    "synthetic_test_negatives": ("simneg", 640),
    "real_heldout_test": ("real", 320),
    "real_heldout_test_imgsz640": ("real", 640),
}


def stage_eval(work: Path, run: str = PACKAGED) -> dict[str, object]:
    """Score ``run``'s best on both test splits and copy it into the package."""
    best = work / run / "best.safetensors"
    det = YoloDetector.from_checkpoint(best)
    t0 = time.monotonic()

    def score(data: str, imgsz: int) -> dict[str, Any]:
        m = evaluate(det, work / data / "data.yaml", split="test", imgsz=imgsz, progress=False)
        return m.as_dict()

    lineage = _lineage(run)
    history, missing = [], []
    for r in lineage:
        h = work / r / "history.json"
        if h.is_file():
            history += json.loads(h.read_text())
        else:  # e.g. a stage continued from the packaged weights copied into ``r``
            logger.warning("no %s: its epochs are not counted in train_seconds", h)
            missing.append(r)
    out = {
        "recipe": RECIPE,
        "weights_from": run,
        **{key: score(data, imgsz) for key, (data, imgsz) in SCORED_SPLITS.items()},
        "real_split": json.loads((work / "real" / "split.json").read_text()),
        "lineage": lineage,
        "history_missing": missing,
        "epochs_done": len(history),
        "train_seconds": sum(h["seconds"] for h in history),
        "eval_seconds": time.monotonic() - t0,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "torch": torch.__version__,
        },
    }
    (work / "metrics.json").write_text(json.dumps(out, indent=1))
    WEIGHTS.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(best, WEIGHTS / "default.safetensors")
    meta = json.loads(best.with_suffix(".json").read_text())
    meta["evaluation"] = {k: out[k] for k in [*SCORED_SPLITS, "real_split"]}
    (WEIGHTS / "default.json").write_text(json.dumps(meta, indent=2) + "\n")
    return out


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=Path("runs/default_detector"))
    stages = ["all", "data", "train", *(c[0] for c in CHAIN), "yolov8n", "eval"]
    ap.add_argument("--stage", choices=stages, default="all")
    ap.add_argument("--eval-run", default=PACKAGED, help="run folder whose best is packaged")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    a.work.mkdir(parents=True, exist_ok=True)
    if a.stage in ("all", "data"):
        stage_data(a.work)
    if a.stage in ("all", "train"):
        stage_train(a.work)
    shipped = _lineage(PACKAGED)[1:]  # "all" runs the stages the packaged model came through
    for key, _, run, _ in CHAIN:
        if a.stage == key or (a.stage == "all" and run in shipped):
            stage_continue(a.work, key)
    if a.stage == "yolov8n":
        stage_yolov8n(a.work)
    if a.stage in ("all", "eval"):
        out = stage_eval(a.work, a.eval_run)
        for k in SCORED_SPLITS:
            m = out[k]
            print(  # noqa: T201
                f"{k}: mAP50 {m['map50']:.3f} mAP50-95 {m['map50_95']:.3f} P {m['precision']:.3f} R {m['recall']:.3f}"
            )


if __name__ == "__main__":
    main()
