"""A simulated vision-language model that answers from the images it is given.

Switch questions: the crop is compared (gradient-orientation and intensity-layout features)
with canonical renders of every switch model and of look-alike distractors; the nearest
template's affordance is the answer, so a bad crop can give a wrong answer. Lamp questions:
the before/after images are compared for glowing (saturated) pixels and overall brightness.
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Mapping, Sequence
from functools import cache
from typing import Any

import cv2
import numpy as np

from spotlight._checks import as_rgb_image, check_in_range
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, look_at
from spotlight.sim._catalog import (
    NOT_A_SWITCH,
    SWITCH_MODELS,
    ModelAffordance,
    make_switch,
    model_affordance,
)
from spotlight.sim._models import Decor, Material, StaticBox, World
from spotlight.sim._render import SensorModel, render
from spotlight.sim._views import look_at_element
from spotlight.types import BBox

__all__ = ["SimulatedVLM", "crop_features", "lamp_glow"]

logger = logging.getLogger(__name__)

_SIZE = 64
_CELL = 8
_BINS = 9
_CHANGES = ("off_to_on", "on_to_off", "no_change", "uncertain")
_STATE_WORDS = re.compile(r"\b(lamp|lamps|light|lights|bulb|shade)\b", re.IGNORECASE)
_ONOFF = re.compile(r"\b(on|off|before|after|state|change|changed)\b", re.IGNORECASE)


def _hog_layout(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    g = cv2.resize(g, (_SIZE, _SIZE), interpolation=cv2.INTER_AREA)
    g = (g - g.mean()) / (g.std() + 2.0)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.hypot(gx, gy)
    ang = np.mod(np.arctan2(gy, gx), np.pi)
    bins = np.minimum((ang / np.pi * _BINS).astype(np.int32), _BINS - 1)
    onehot = np.zeros((_SIZE, _SIZE, _BINS), np.float32)
    np.put_along_axis(onehot, bins[:, :, None], mag[:, :, None], axis=2)
    n = _SIZE // _CELL
    hog = np.sqrt(onehot.reshape(n, _CELL, n, _CELL, _BINS).sum(axis=(1, 3))).ravel()
    hog = (hog / (np.linalg.norm(hog) + 1e-6)).astype(np.float32)
    inten = cv2.resize(g, (16, 16), interpolation=cv2.INTER_AREA).ravel().astype(np.float32)
    inten = inten / (np.linalg.norm(inten) + 1e-6)
    return hog, inten


def crop_features(crop: np.ndarray) -> np.ndarray:
    """(D,) unit feature of an RGB crop.

    Gradient-orientation cells and the intensity layout of the whole crop and of its central
    part, the colourfulness of the centre and the aspect ratio. Invariant to brightness and contrast (the crop is standardised first).
    """
    h, w = crop.shape[:2]
    g = cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY).astype(np.float32)
    hog, inten = _hog_layout(g)
    y0, y1, x0, x1 = (
        int(0.25 * h),
        max(int(0.75 * h), int(0.25 * h) + 1),
        int(0.25 * w),
        max(int(0.75 * w), int(0.25 * w) + 1),
    )
    hog_c, inten_c = _hog_layout(g[y0:y1, x0:x1])
    c = cv2.resize(crop[y0:y1, x0:x1], (8, 8), interpolation=cv2.INTER_AREA).astype(np.float32)
    chroma = (c.max(axis=2) - c.min(axis=2)).ravel() / 255.0
    aspect = np.array([np.log(max(w, 1) / max(h, 1))], np.float32)
    f = np.concatenate([hog, 0.7 * inten, hog_c, 0.7 * inten_c, 3.0 * chroma, 0.8 * aspect]).astype(
        np.float32
    )
    out: np.ndarray = f / (np.linalg.norm(f) + 1e-6)
    return out


def lamp_glow(image: np.ndarray) -> tuple[float, float]:
    """(fraction of glowing pixels, mean luminance in [0, 1]) of an RGB image.

    A pixel glows when all channels are near saturation (≥ 240).
    """
    lum = image.mean(axis=2)
    glow = float((image.min(axis=2) >= 240).mean())
    return glow, float(lum.mean() / 255.0)


def _template_world(
    model: str | None, decor_kind: str | None, plate: tuple[float, float, float] | None
) -> World:
    wall = StaticBox(
        name="wall",
        center=(-0.05, 0.0, 1.2),
        size=(0.1, 4.0, 2.4),
        material=Material(color=(0.82, 0.81, 0.78), texture="paint"),
    )
    elements = []
    decor = []
    if model is not None:
        elements.append(
            make_switch("t", model, (0.01, 0.0, 1.2), (1.0, 0.0, 0.0), plate_color=plate)
        )
    if decor_kind is not None:
        size = {
            "socket": (0.085, 0.085),
            "thermostat": (0.09, 0.12),
            "frame": (0.16, 0.12),
            "vent": (0.2, 0.12),
        }[decor_kind]
        decor.append(
            Decor(
                decor_id="t",
                kind=decor_kind,
                center=(0.01, 0.0, 1.2),
                normal=(1.0, 0.0, 0.0),
                size=size,
                color=plate or (0.93, 0.93, 0.9),
            )
        )
    return World(name="template", boxes=[wall], elements=elements, decor=decor, ambient=0.6)


@cache
def _canonical_templates() -> tuple[np.ndarray, list[ModelAffordance]]:
    """Features of canonical renders of every switch model, distractor and plain wall (cached)."""
    feats: list[np.ndarray] = []
    labels: list[ModelAffordance] = []
    K = CameraIntrinsics(300.0, 300.0, 79.5, 79.5, 160, 160)
    rng = np.random.default_rng(0)
    sensor = SensorModel.ideal()
    variants: list[tuple[str | None, str | None, tuple[float, float, float] | None]] = []
    for m in SWITCH_MODELS:
        variants.append((m, None, None))
        if m not in ("push_black", "push_small"):
            variants.append((m, None, (0.86, 0.86, 0.87)))
    for kind in ("socket", "thermostat", "frame", "vent"):
        variants.append((None, kind, (0.93, 0.93, 0.9)))
    for model, decor_kind, plate in variants:
        world = _template_world(model, decor_kind, plate)
        label = model_affordance(model) if model is not None else NOT_A_SWITCH
        for yaw, pitch in ((0, 0), (20, 0), (-20, 0), (40, 0), (-40, 0), (0, 20), (0, -20)):
            if model is not None:
                T = look_at_element(world, "t", distance=0.4, yaw_deg=yaw, pitch_deg=pitch)
            else:
                T = look_at(
                    (0.4, 0.4 * np.tan(np.radians(yaw)), 1.2 + 0.4 * np.tan(np.radians(pitch))),
                    (0.0, 0.0, 1.2),
                )
            out = render(world, T, K, rng=rng, sensor=sensor)
            if out.truth:
                box = out.truth[0].bbox
            else:  # a decor item: project its extent from the labels mask
                ys, xs = np.nonzero(out.labels == 3)
                if len(xs) == 0:
                    continue
                box = BBox(xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5)
            for margin in (0.0, 0.15, 0.3):
                feats.append(crop_features(_crop(out.frame.rgb, box, margin)))
                labels.append(label)
    # plain wall patches
    wall = _template_world(None, None, (0.9, 0.9, 0.9))
    for k in range(6):
        T = look_at((0.4, 0.05 * k, 1.2), (0.0, 0.05 * k - 0.1, 1.1 + 0.04 * k))
        out = render(wall, T, K, rng=rng, sensor=SensorModel())
        feats.append(crop_features(out.frame.rgb[40:120, 40:120]))
        labels.append(NOT_A_SWITCH)
    return np.stack(feats), labels


class SimulatedVLM:
    """A VLM stand-in implementing ``complete(prompt, images, *, schema=None) -> str``.

    It tells the two question types apart by the schema's keys or the prompt's words and the
    number of images: a switch question sends one crop; a lamp question mentions the lamp/light
    and its on/off state and sends a before/after pair. With ``schema`` it answers JSON with
    exactly the schema's keys (``switch_type, button_count, arrangement, symbol_hint`` or
    ``change``); otherwise it varies the phrasing (the authors' comma format, sentences,
    ``key: value`` lines). With probability ``error_rate`` an answer is wrong but well formed.

    Args:
        world: The world (kept for reference; answers come only from the images).
        error_rate: Probability of a wrong answer, in [0, 1].
        seed: Seed of the phrasing and of the injected errors.
    """

    def __init__(
        self, world: World | None = None, *, error_rate: float = 0.0, seed: int = 0
    ) -> None:
        if world is not None and not isinstance(world, World):
            raise InvalidInputError(
                f"world: expected a World or None, got {type(world).__name__}", argument="world"
            )
        self.world = world
        self.error_rate = check_in_range("error_rate", error_rate, 0.0, 1.0)
        self._rng = np.random.default_rng(seed)
        self.calls = 0

    def classify_crop(self, crop: np.ndarray) -> ModelAffordance:
        """The affordance of the nearest canonical template to ``crop`` (no error injection)."""
        feats, labels = _canonical_templates()
        sims = feats @ crop_features(as_rgb_image("crop", crop))
        return labels[int(np.argmax(sims))]

    @staticmethod
    def compare_lamp(before: np.ndarray, after: np.ndarray) -> str:
        """``off_to_on``, ``on_to_off``, ``no_change`` or ``uncertain`` from a before/after pair."""
        g0, l0 = lamp_glow(before)
        g1, l1 = lamp_glow(after)
        thr = 0.002
        if g1 - g0 > thr and g1 > 1.8 * g0:
            return "off_to_on"
        if g0 - g1 > thr and g0 > 1.8 * g1:
            return "on_to_off"
        ratio = (l1 + 1e-3) / (l0 + 1e-3)
        if abs(np.log(ratio)) < 0.35:
            return "no_change"
        return "uncertain"

    # -- the client interface -------------------------------------------------------------------
    def complete(
        self, prompt: str, images: Sequence[np.ndarray], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Answer ``prompt`` about ``images`` ((H, W, 3) uint8 RGB each).

        Raises:
            InvalidInputError: For a non-string prompt, no images, or bad images.
        """
        if not isinstance(prompt, str):
            raise InvalidInputError("prompt: expected a string", argument="prompt")
        imgs = [as_rgb_image(f"images[{i}]", im) for i, im in enumerate(images)]
        if not imgs:
            raise InvalidInputError("images: need at least one image", argument="images")
        self.calls += 1
        keys = _schema_keys(schema)
        wrong = bool(self._rng.random() < self.error_rate)
        if "change" in keys or (not keys and self._is_lamp_question(prompt, imgs)):
            change = "uncertain" if len(imgs) < 2 else self.compare_lamp(imgs[0], imgs[1])
            if wrong:
                change = str(self._rng.choice([c for c in _CHANGES if c != change]))
            return (
                json.dumps({"change": change})
                if schema is not None
                else self._phrase_change(change)
            )
        aff = self.classify_crop(imgs[0])
        if wrong:
            aff = self._wrong(aff)
        if schema is not None:
            return json.dumps(
                {
                    "switch_type": aff.switch_type,
                    "button_count": aff.button_count,
                    "arrangement": aff.arrangement,
                    "symbol_hint": aff.symbol_hint,
                }
            )
        return self._phrase_affordance(aff, paper="Format:" in prompt)

    @staticmethod
    def _is_lamp_question(prompt: str, imgs: list[np.ndarray]) -> bool:
        return len(imgs) >= 2 and bool(_STATE_WORDS.search(prompt)) and bool(_ONOFF.search(prompt))

    def _wrong(self, aff: ModelAffordance) -> ModelAffordance:
        options = {model_affordance(m) for m in SWITCH_MODELS} | {NOT_A_SWITCH}
        options.discard(aff)
        ordered = sorted(
            options, key=lambda a: (a.switch_type, a.button_count, a.arrangement, a.symbol_hint)
        )
        return ordered[int(self._rng.integers(len(ordered)))]

    # -- phrasing -------------------------------------------------------------------------------
    def _phrase_affordance(self, a: ModelAffordance, *, paper: bool) -> str:
        style = 0 if paper else int(self._rng.integers(4))
        if a.switch_type == "not_a_switch":
            return (
                "none, none, none, no symbols present",
                "This is not a light switch; it looks like a socket or another wall fitting.",
                "switch type: not a switch\nbutton count: 1\narrangement: single\nsymbols: none",
                "I don't think this is a light switch at all.",
            )[style]
        kind = {
            "push_button": "push button",
            "rocker": "rocker",
            "rotary": "rotary knob",
            "toggle": "toggle",
        }[a.switch_type]
        count = {1: "single", 2: "double", 3: "triple", 4: "four"}[a.button_count]
        arr = {
            "single": "none",
            "side_by_side": "buttons side-by-side",
            "stacked": "buttons stacked vertically",
            "grid": "buttons in a grid",
        }[a.arrangement]
        sym = {
            "top_bottom": "top/bot push",
            "left_right": "left/right push",
            "center": "center push",
            "none": "no symbols present",
        }[a.symbol_hint]
        if style == 0:
            t = {
                "push_button": "push button switch",
                "rocker": "rocker switch",
                "rotary": "rotating switch",
                "toggle": "toggle switch",
            }[a.switch_type]
            return f"{t}, {count}, {arr}, {sym}"
        if style == 1:
            layout = {
                "single": "",
                "side_by_side": ", the buttons side by side",
                "stacked": ", the buttons stacked vertically",
                "grid": ", the buttons arranged in a 2x2 grid",
            }[a.arrangement]
            marks = {
                "top_bottom": " with arrows pointing up and down",
                "left_right": "; the symbols say press the left or right side",
                "center": " with a dot in the centre",
                "none": " and no symbols",
            }[a.symbol_hint]
            n = {1: "a single", 2: "a double", 3: "a triple", 4: "a four-button"}[a.button_count]
            return f"This looks like {n} {kind} switch{layout}{marks}."
        if style == 2:
            return f"switch type: {kind}\nbutton count: {a.button_count}\narrangement: {a.arrangement.replace('_', '-')}\nsymbols: {a.symbol_hint.replace('_', '/')}"
        return "Here is what I see: " + json.dumps(
            {
                "switch_type": a.switch_type,
                "button_count": a.button_count,
                "arrangement": a.arrangement,
                "symbol_hint": a.symbol_hint,
            }
        )

    def _phrase_change(self, change: str) -> str:
        lines = {
            "off_to_on": (
                "The lamp's shade is glowing in the second image and was dark before.",
                "The lamp turned on.",
            ),
            "on_to_off": ("The lamp was glowing before and is dark now.", "The lamp switched off."),
            "no_change": (
                "The lamp looks the same in both images; only the exposure differs slightly.",
                "The lamp state did not change.",
            ),
            "uncertain": (
                "The brightness changed but I cannot see the lamp itself clearly.",
                "I cannot tell whether the lamp changed.",
            ),
        }[change]
        style = int(self._rng.integers(3))
        if style == 0:
            return f"{lines[0]}\nVERDICT: {change}"
        if style == 1:
            return lines[1]
        return f"{lines[0]} {lines[1]}"


def _crop(img: np.ndarray, box: Any, margin: float) -> np.ndarray:
    H, W = img.shape[:2]
    mx, my = box.width * margin, box.height * margin
    x0, y0 = max(0, int(np.floor(box.x1 - mx + 0.5))), max(0, int(np.floor(box.y1 - my + 0.5)))
    x1, y1 = min(W, int(np.ceil(box.x2 + mx - 0.5))), min(H, int(np.ceil(box.y2 + my - 0.5)))
    return img[y0 : max(y1, y0 + 1), x0 : max(x1, x0 + 1)]


def _schema_keys(schema: Mapping[str, Any] | None) -> set[str]:
    if schema is None:
        return set()
    if not isinstance(schema, Mapping):
        raise InvalidInputError("schema: expected a JSON-schema mapping or None", argument="schema")
    inner = schema.get("schema", schema)
    props = inner.get("properties", {}) if isinstance(inner, Mapping) else {}
    return set(props) if isinstance(props, Mapping) else set()
