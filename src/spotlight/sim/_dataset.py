"""Synthetic YOLO dataset: random walls with switches and look-alike distractors."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import cv2
import numpy as np

from spotlight._checks import check_in_range, check_positive_int
from spotlight._progress import progress_iter
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics
from spotlight.sim._catalog import SWITCH_MODELS, make_switch
from spotlight.sim._models import Decor, Lamp, Material, StaticBox, SwitchElement, World
from spotlight.sim._render import SensorModel, render
from spotlight.sim._views import random_camera_pose

__all__ = ["random_wall_world", "write_yolo_dataset"]

logger = logging.getLogger(__name__)

_MIN_CAMERA_HEIGHT = 0.25  # metres above the floor (z = 0)

_WALL_COLORS = [
    (0.88, 0.87, 0.84),
    (0.8, 0.82, 0.85),
    (0.9, 0.85, 0.75),
    (0.65, 0.7, 0.6),
    (0.55, 0.6, 0.7),
    (0.95, 0.95, 0.95),
    (0.35, 0.35, 0.38),
    (0.7, 0.55, 0.45),
]
_PLATE_COLORS = [
    (0.95, 0.95, 0.93),
    (0.92, 0.9, 0.84),
    (0.85, 0.85, 0.86),
    (0.06, 0.06, 0.07),
    (0.6, 0.6, 0.62),
    (0.75, 0.65, 0.45),
]


def _pick(
    rng: np.random.Generator, options: list[tuple[float, float, float]]
) -> tuple[float, float, float]:
    c = np.clip(
        np.asarray(options[int(rng.integers(len(options)))]) + rng.uniform(-0.04, 0.04, 3), 0, 1
    )
    return (float(c[0]), float(c[1]), float(c[2]))


def _check_count_range(name: str, value: object) -> tuple[int, int]:
    """``value`` as an inclusive ``(low, high)`` range of counts, 0 <= low <= high."""
    ok = (
        isinstance(value, tuple | list)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
        and 0 <= value[0] <= value[1]
    )
    if not ok:
        raise InvalidInputError(
            f"{name}: need an inclusive range (low, high) of integers with 0 <= low <= high, "
            f"got {value!r}",
            argument=name,
        )
    return int(value[0]), int(value[1])  # type: ignore[index]


def random_wall_world(
    rng: np.random.Generator,
    *,
    n_switches: tuple[int, int] = (1, 4),
    n_distractors: tuple[int, int] = (0, 3),
    shelf_fraction: float = 0.0,
) -> World:
    """A wall (plane x = 0, normal +x) with random switches, distractors, floor, lamps and light.

    With probability ``shelf_fraction`` the switches are mounted instead on panels in the cubes of
    a random cube shelf standing against the wall (like the paper's test rig); the other panels
    carry distractors or stay empty (large square plates that are not switches).

    Args:
        rng: Random generator.
        n_switches: Inclusive range of the number of switches.
        n_distractors: Inclusive range of the number of sockets / frames / thermostats / vents.
        shelf_fraction: Probability in [0, 1] of a shelf scene (0 draws no extra random numbers,
            so worlds stay those of earlier versions).

    Returns:
        A :class:`World` named ``"wall"``; switches are ``sw<k>``.

    Raises:
        InvalidInputError: For a ``shelf_fraction`` outside [0, 1] or a bad count range.
    """
    shelf_fraction = check_in_range("shelf_fraction", shelf_fraction, 0.0, 1.0)
    n_switches = _check_count_range("n_switches", n_switches)
    n_distractors = _check_count_range("n_distractors", n_distractors)
    wall_mat = Material(
        color=_pick(rng, _WALL_COLORS),
        texture=("paint", "paint", "tiles", "wood", "plain")[int(rng.integers(5))],
        texture_strength=float(rng.uniform(0.02, 0.12)),
        texture_scale=float(rng.uniform(0.6, 1.6)),
    )
    boxes = [
        StaticBox(name="wall", center=(-0.05, 0.0, 2.0), size=(0.1, 14.0, 4.0), material=wall_mat),
        StaticBox(
            name="floor",
            center=(2.0, 0.0, -0.05),
            size=(8.0, 12.0, 0.1),
            material=Material(color=_pick(rng, _WALL_COLORS), texture="wood", texture_strength=0.1),
        ),
    ]
    # some clutter: a cabinet or a door frame next to the switches
    for k in range(int(rng.integers(0, 3))):
        w, d, h = rng.uniform(0.3, 1.2), rng.uniform(0.3, 0.6), rng.uniform(0.4, 1.0)
        boxes.append(
            StaticBox(
                name=f"clutter{k}",
                center=(d / 2, float(rng.uniform(-3, 3)), h / 2),
                size=(d, w, h),
                material=Material(
                    color=_pick(rng, _WALL_COLORS), texture="wood", texture_strength=0.08
                ),
            )
        )
    mounts: list[tuple[float, float, float]] = []  # free panel front centres of a shelf
    if shelf_fraction > 0 and rng.random() < shelf_fraction:
        shelf_boxes, mounts = _shelf(rng)
        boxes += shelf_boxes
    elements: list[SwitchElement] = []
    taken: list[tuple[float, float, float]] = []

    def place(half: float) -> tuple[float, float] | None:
        for _ in range(20):
            y, z = float(rng.uniform(-1.2, 1.2)), float(rng.uniform(0.3, 1.7))
            if all(
                abs(y - ty) > half + th + 0.02 or abs(z - tz) > half + th + 0.02
                for ty, tz, th in taken
            ):
                taken.append((y, z, half))
                return y, z
        return None

    ns = int(rng.integers(n_switches[0], n_switches[1] + 1))
    gang = not mounts and rng.random() < 0.3  # switches side by side, as next to a door
    y0, z0 = float(rng.uniform(-0.8, 0.8)), float(rng.uniform(0.8, 1.4))
    for k in range(ns):
        model = SWITCH_MODELS[int(rng.integers(len(SWITCH_MODELS)))]
        scale = float(rng.uniform(0.8, 1.25))
        x = 0.0
        if mounts:
            x, py, pz = mounts.pop()
            pos: tuple[float, float] | None = (py, pz)
        elif gang:
            pos = (y0 + k * 0.095 * scale, z0)
            taken.append((y0 + k * 0.095 * scale, z0, 0.06))
        else:
            pos = place(0.09 * scale)
        if pos is None:
            continue
        plate = _pick(rng, _PLATE_COLORS)
        button = plate if rng.random() < 0.7 else _pick(rng, _PLATE_COLORS)
        elements.append(
            make_switch(
                f"sw{k}",
                model,
                (x + 0.01 * scale, pos[0], pos[1]),
                (1.0, 0.0, 0.0),
                plate_color=plate,
                button_color=button,
                scale=scale,
                state=bool(rng.random() < 0.5),
            )
        )
    decor = []
    for k in range(int(rng.integers(n_distractors[0], n_distractors[1] + 1))):
        kind = ("socket", "socket", "frame", "thermostat", "vent")[int(rng.integers(5))]
        size = {
            "socket": (0.085, 0.085),
            "frame": (rng.uniform(0.2, 0.7), rng.uniform(0.2, 0.6)),
            "thermostat": (0.09, 0.12),
            "vent": (0.2, 0.12),
        }[kind]
        x = 0.0
        if mounts and kind != "frame":
            x, py, pz = mounts.pop()
            pos = (py, pz)
        else:
            pos = place(max(size) / 2)
        if pos is None:
            continue
        depth = 0.02 if kind in ("frame", "thermostat") else 0.01
        decor.append(
            Decor(
                decor_id=f"d{k}",
                kind=kind,
                center=(x + depth, pos[0], pos[1]),
                normal=(1.0, 0.0, 0.0),
                size=(float(size[0]), float(size[1])),
                depth=depth,
                color=_pick(rng, _PLATE_COLORS if kind != "frame" else _WALL_COLORS),
            )
        )
    lamps = []
    if rng.random() < 0.6:
        lamps.append(
            Lamp(
                lamp_id="lamp",
                kind="standing",
                position=(
                    float(rng.uniform(0.4, 1.5)),
                    float(rng.uniform(-2.0, 2.0)),
                    float(rng.uniform(1.2, 1.7)),
                ),
                state=bool(rng.random() < 0.6),
                intensity=float(rng.uniform(0.5, 1.5)),
            )
        )
    ang = rng.uniform(0, 2 * math.pi)
    key = (float(math.cos(ang)), float(math.sin(ang)), float(rng.uniform(0.2, 1.5)))
    return World(
        name="wall",
        seed=int(rng.integers(1 << 30)),
        boxes=boxes,
        elements=elements,
        lamps=lamps,
        decor=decor,
        ambient=float(rng.uniform(0.2, 0.7)),
        key_light=key,
        key_strength=float(rng.uniform(0.0, 0.5)),
        floor_bounds=[(0.3, -5.0, 5.0, 5.0)],
    )


def _shelf(rng: np.random.Generator) -> tuple[list[StaticBox], list[tuple[float, float, float]]]:
    """A random cube shelf against the wall, a panel at the front of most cubes.

    Returns:
        The shelf's boxes and the front centres ``(x, y, z)`` (world frame, metres) of its panels,
        shuffled, each jittered within its cube.
    """
    rows, cols = int(rng.integers(2, 5)), int(rng.integers(2, 5))
    cube, depth = float(rng.uniform(0.25, 0.42)), float(rng.uniform(0.3, 0.45))
    outer, inner = float(rng.uniform(0.02, 0.05)), float(rng.uniform(0.012, 0.03))
    width = 2 * outer + cols * cube + (cols - 1) * inner
    height = 2 * outer + rows * cube + (rows - 1) * inner
    y0, z0 = float(rng.uniform(-1.0, 1.0)) - width / 2, float(rng.uniform(0.02, 0.5))
    board = Material(
        color=_pick(rng, _WALL_COLORS + _PLATE_COLORS[:3]),
        texture="wood",
        texture_strength=float(rng.uniform(0.02, 0.08)),
    )
    panel = Material(
        color=_pick(rng, _WALL_COLORS),
        texture=("wood", "plain", "paint")[int(rng.integers(3))],
        texture_strength=float(rng.uniform(0.02, 0.08)),
    )
    xc, yc, zc = depth / 2, y0 + width / 2, z0 + height / 2
    boxes = [
        StaticBox(name="shelf_left", center=(xc, y0 + outer / 2, zc), size=(depth, outer, height),
                  material=board),
        StaticBox(name="shelf_right", center=(xc, y0 + width - outer / 2, zc),
                  size=(depth, outer, height), material=board),
        StaticBox(name="shelf_bottom", center=(xc, yc, z0 + outer / 2), size=(depth, width, outer),
                  material=board),
        StaticBox(name="shelf_top", center=(xc, yc, z0 + height - outer / 2),
                  size=(depth, width, outer), material=board),
    ]  # fmt: skip
    for i in range(1, cols):
        y = y0 + outer + i * (cube + inner) - inner / 2
        boxes.append(
            StaticBox(name=f"shelf_v{i}", center=(xc, y, zc),
                      size=(depth, inner, height - 2 * outer), material=board)
        )  # fmt: skip
    for i in range(1, rows):
        z = z0 + outer + i * (cube + inner) - inner / 2
        boxes.append(
            StaticBox(name=f"shelf_h{i}", center=(xc, yc, z),
                      size=(depth, width - 2 * outer, inner), material=board)
        )  # fmt: skip
    mounts = []
    front = depth - float(rng.uniform(0.005, 0.04))  # panels sit a little behind the boards
    for r in range(rows):
        for c in range(cols):
            if rng.random() < 0.2:
                continue  # an open cube
            y = y0 + outer + c * (cube + inner) + cube / 2
            z = z0 + outer + r * (cube + inner) + cube / 2
            boxes.append(
                StaticBox(name=f"shelf_panel{r}_{c}", center=(front - 0.006, y, z),
                          size=(0.012, cube, cube), material=panel)
            )  # fmt: skip
            j = max(cube / 2 - 0.08, 0.0)  # the switch stays on its panel
            mounts.append((front, y + float(rng.uniform(-j, j)), z + float(rng.uniform(-j, j))))
    order = rng.permutation(len(mounts))
    return boxes, [mounts[int(k)] for k in order]


def _split_of(i: int, n: int, split: tuple[float, float, float]) -> str:
    f = (i + 0.5) / n
    if f < split[0]:
        return "train"
    if f < split[0] + split[1]:
        return "val"
    return "test"


def write_yolo_dataset(
    out_dir: str | Path,
    n_images: int,
    *,
    seed: int = 0,
    imgsz: int = 640,
    split: tuple[float, float, float] = (0.8, 0.1, 0.1),
    views_per_scene: int = 8,
    min_pixels: int = 20,
    shelf_fraction: float = 0.25,
    n_distractors: tuple[int, int] = (0, 3),
    progress: bool = True,
) -> Path:
    """Write an ultralytics-style YOLO dataset of rendered switches (class 0 ``"switch"``).

    Layout: ``images/{train,val,test}/*.jpg``, ``labels/{train,val,test}/*.txt`` (one
    ``0 cx cy w h`` line per visible switch, normalised) and ``data.yaml``. Views come from
    0.3 m to 3 m at up to ±60° from the wall normal, with random lighting, exposure, camera
    roll, field of view and distractors that are not switches (sockets, picture frames,
    thermostats, vents). Images of one scene stay in one split.

    Args:
        out_dir: Output folder (created).
        n_images: Number of images (> 0).
        seed: Seed of everything random.
        imgsz: Square image size in pixels.
        split: Train/val/test fractions (sum 1).
        views_per_scene: Images rendered per random wall.
        min_pixels: A switch needs this many visible pixels to be labelled.
        shelf_fraction: Fraction of scenes whose switches sit on the panels of a cube shelf
            (see :func:`random_wall_world`; 0: walls only, as in earlier versions).
        n_distractors: Inclusive range of the number of look-alikes per scene (sockets, frames,
            thermostats, vents); more of them make a set of hard negatives.
        progress: Show a progress bar.

    Returns:
        Path of ``data.yaml``.

    Raises:
        InvalidInputError: For a bad ``n_images``, ``imgsz``, ``split``, ``shelf_fraction`` or
            ``n_distractors``.
    """
    n_images = check_positive_int("n_images", n_images)
    if isinstance(imgsz, bool) or not isinstance(imgsz, int) or not 32 <= imgsz <= 4096:
        raise InvalidInputError(
            f"imgsz: must be an integer in [32, 4096], got {imgsz!r}", argument="imgsz"
        )
    if len(split) != 3 or min(split) < 0 or abs(sum(split) - 1.0) > 1e-6:
        raise InvalidInputError(
            f"split: need three non-negative fractions summing to 1, got {split}", argument="split"
        )
    shelf_fraction = check_in_range("shelf_fraction", shelf_fraction, 0.0, 1.0)
    n_distractors = _check_count_range("n_distractors", n_distractors)
    root = Path(out_dir)
    for part in ("train", "val", "test"):
        (root / "images" / part).mkdir(parents=True, exist_ok=True)
        (root / "labels" / part).mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    n_scenes = math.ceil(n_images / views_per_scene)
    world: World | None = None
    base_sensor = SensorModel()
    n_boxes = 0
    for i in progress_iter(range(n_images), desc="rendering dataset", progress=progress):
        scene_idx = i // views_per_scene
        if i % views_per_scene == 0 or world is None:
            world = random_wall_world(
                rng, n_distractors=n_distractors, shelf_fraction=shelf_fraction
            )
        part = _split_of(scene_idx, n_scenes, split)
        hfov = float(rng.uniform(50.0, 75.0))
        f = 0.5 * imgsz / math.tan(math.radians(hfov) / 2)
        K = CameraIntrinsics(f, f, (imgsz - 1) / 2, (imgsz - 1) / 2, imgsz, imgsz)
        if world.switches and rng.random() < 0.9:
            target = world.switches[int(rng.integers(len(world.switches)))]
            center = target.center
        else:
            center = (0.0, float(rng.uniform(-1, 1)), float(rng.uniform(0.5, 1.6)))
        T = random_camera_pose(center, (1.0, 0.0, 0.0), rng, min_height=_MIN_CAMERA_HEIGHT)
        sensor = SensorModel(
            exposure=float(np.exp(rng.normal(0.0, 0.35))),
            rgb_noise=float(rng.uniform(1.0, 5.0)),
            blur_sigma=float(rng.uniform(0.3, 1.3)),
            depth_sigma_a=base_sensor.depth_sigma_a,
        )
        out = render(world, T, K, rng=rng, sensor=sensor, min_pixels=min_pixels, with_depth=False)
        lines = []
        for t in out.truth:
            if t.kind != "switch":
                continue
            b = t.bbox.clip(imgsz, imgsz)
            if b.width < 3 or b.height < 3:
                continue
            cx, cy, w, h = b.yolo(imgsz, imgsz)
            lines.append(f"0 {cx:.6f} {cy:.6f} {w:.6f} {h:.6f}")
        n_boxes += len(lines)
        name = f"sim_{seed}_{i:06d}"
        cv2.imwrite(
            str(root / "images" / part / f"{name}.jpg"),
            out.frame.rgb[:, :, ::-1],
            [cv2.IMWRITE_JPEG_QUALITY, 92],
        )
        (root / "labels" / part / f"{name}.txt").write_text(
            "\n".join(lines) + ("\n" if lines else ""), encoding="utf-8"
        )
    yaml_path = root / "data.yaml"
    yaml_path.write_text(
        f"# synthetic switch dataset written by spotlight.sim.write_yolo_dataset (seed {seed})\n"
        f"path: {root.resolve()}\n"
        "train: images/train\nval: images/val\ntest: images/test\n"
        "nc: 1\nnames:\n  0: switch\n",
        encoding="utf-8",
    )
    logger.info("wrote %d images with %d switch boxes to %s", n_images, n_boxes, root)
    return yaml_path
