"""Prompt + client + parser, tied together; and a cheap photometric lamp pre-check.

:func:`predict_affordance`, :func:`query_state_change` (each with its config beside it),
:func:`photometric_change`, :func:`crop_image`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field

from spotlight._checks import check_config, check_in_range
from spotlight._config import FrozenConfig
from spotlight._typing import ImageU8
from spotlight.affordance._answers import StateChange, SwitchAffordance
from spotlight.affordance._images import check_rgb
from spotlight.affordance._parse import parse_affordance, parse_state_change
from spotlight.affordance._prompts import (
    REASK_SUFFIX,
    PromptVariant,
    affordance_prompt,
    state_change_prompt,
)
from spotlight.affordance._vlm import VLMClient
from spotlight.errors import InvalidInputError, VLMResponseError
from spotlight.types import BBox

__all__ = [
    "AffordanceConfig",
    "AffordanceQuery",
    "PhotometricChange",
    "StateChangeConfig",
    "StateChangeQuery",
    "crop_image",
    "photometric_change",
    "predict_affordance",
    "query_state_change",
]

logger = logging.getLogger(__name__)

_SATURATED = 0.97  # luminance (0..1) treated as clipped


class AffordanceConfig(FrozenConfig):
    """Settings of :func:`predict_affordance` (pydantic, frozen; an impossible value names its field)."""

    variant: PromptVariant = Field(
        "default",
        description="'default' (JSON prompt) or 'paper' (the authors' comma-format prompt).",
    )
    structured: bool = Field(
        True, description="Request structured output with SwitchAffordance.json_schema()."
    )
    max_reasks: int = Field(
        1,
        ge=0,
        le=5,
        description="After an unusable answer (VLMResponseError from the client or the parser), "
        "ask again this many times with a note on what went wrong.",
    )


class StateChangeConfig(FrozenConfig):
    """Settings of :func:`query_state_change` (pydantic, frozen; an impossible value names its field)."""

    variant: PromptVariant = Field(
        "default", description="'default' (verdict-line prompt) or 'paper' (the authors' prompt)."
    )
    structured: bool = Field(False, description='Request structured output {"change": ...}.')
    max_reasks: int = Field(1, ge=0, le=5, description="Re-asks after an unusable answer.")
    precheck: bool = Field(
        False,
        description="Run photometric_change first and answer no_change without a VLM call when "
        "the brightness did not change.",
    )
    precheck_threshold: float = Field(
        0.03, ge=0.0, le=1.0, description="threshold of the photometric pre-check."
    )


@dataclass(frozen=True)
class AffordanceQuery:
    """What :func:`predict_affordance` returns: the affordance, the prompts sent, every raw answer.

    Attributes:
        affordance: The parsed answer (``affordance.assumed`` names the fields the VLM left out
            and the parser filled in by default).
        answers: Every raw answer text, in order (the last one parsed).
        prompts: The prompt of each attempt (re-asks carry a note on what went wrong).
    """

    affordance: SwitchAffordance
    answers: tuple[str, ...]
    prompts: tuple[str, ...]

    @property
    def attempts(self) -> int:
        """How many times the VLM was asked (1 + re-asks)."""
        return len(self.prompts)


@dataclass(frozen=True)
class PhotometricChange:
    """Result of :func:`photometric_change`.

    Attributes:
        delta: Exposure-compensated change of the region's mean luminance, as a fraction of full
            scale (−1..1); positive = brighter after.
        changed_fraction: Fraction of region pixels whose compensated luminance moved by more
            than 10 % of full scale.
        gain: Exposure ratio after/before estimated from the pixels outside the region (1 when
            there are none).
        changed: Whether ``|delta|`` or ``changed_fraction`` reached the threshold.
    """

    delta: float
    changed_fraction: float
    gain: float
    changed: bool

    @property
    def direction(self) -> int:
        """+1 brighter, −1 darker, 0 unchanged."""
        if not self.changed:
            return 0
        return 1 if self.delta > 0 else -1


@dataclass(frozen=True)
class StateChangeQuery:
    """What :func:`query_state_change` returns: the verdict and its intermediates.

    Attributes:
        change: Exactly one :class:`StateChange`.
        answers: Every raw answer text (empty when the pre-check skipped the VLM).
        photometric: The :func:`photometric_change` pre-check, when it ran.
    """

    change: StateChange
    answers: tuple[str, ...]
    photometric: PhotometricChange | None

    @property
    def skipped_vlm(self) -> bool:
        """Whether the photometric pre-check decided without asking the VLM."""
        return not self.answers


_AFFORDANCE = AffordanceConfig()
_STATE_CHANGE = StateChangeConfig()


def _ask(
    client: VLMClient,
    prompt: str,
    images: list[ImageU8],
    schema: dict[str, Any] | None,
    parse: Any,
    max_reasks: int,
) -> tuple[Any, tuple[str, ...], tuple[str, ...]]:
    answers: list[str] = []
    prompts: list[str] = []
    current = prompt
    for attempt in range(max_reasks + 1):
        prompts.append(current)
        try:
            text = client.complete(current, images, schema=schema)
            answers.append(text)
            return parse(text), tuple(answers), tuple(prompts)
        except VLMResponseError as exc:
            if exc.raw is not None and (not answers or answers[-1] != exc.raw):
                answers.append(exc.raw)
            if attempt == max_reasks:
                raise
            reason = str(exc).split("; answer was")[0][:200]
            logger.info("VLM answer unusable (%s); re-asking", reason)
            current = prompt + REASK_SUFFIX.format(reason=reason)
    raise AssertionError("unreachable")  # pragma: no cover


def predict_affordance(
    client: VLMClient, crop: ImageU8, *, config: AffordanceConfig = _AFFORDANCE
) -> AffordanceQuery:
    """Ask ``client`` what the switch in ``crop`` affords.

    Args:
        client: Any :class:`~spotlight.affordance.VLMClient`.
        crop: (H, W, 3) uint8 RGB close-up of the element (see :func:`crop_image`).
        config: Prompt variant, structured output and re-asks (see :class:`AffordanceConfig`).

    Returns:
        An :class:`AffordanceQuery`: ``.affordance`` is the parsed
        :class:`SwitchAffordance`, with the prompts sent and the raw answers.

    Raises:
        InvalidInputError: If ``crop`` is not a uint8 RGB image or ``config`` is not an
            :class:`AffordanceConfig`.
        VLMResponseError: If the last answer is still unusable.
        VLMError: Transport failures (not re-asked; the client already retried).
    """
    cfg = check_config(config, AffordanceConfig)
    img = check_rgb("crop", crop)
    prompt = affordance_prompt(cfg.variant)
    schema = SwitchAffordance.json_schema() if cfg.structured else None
    aff, answers, prompts = _ask(client, prompt, [img], schema, parse_affordance, cfg.max_reasks)
    if aff.assumed:
        logger.info("affordance %s: not stated by the VLM, defaults used", aff.describe())
    return AffordanceQuery(aff, answers, prompts)


def _luma(img: ImageU8) -> np.ndarray[Any, np.dtype[np.float64]]:
    f = img.astype(np.float64) / 255.0
    out: np.ndarray[Any, np.dtype[np.float64]] = f @ np.array([0.299, 0.587, 0.114])
    return out


def photometric_change(
    before: ImageU8,
    after: ImageU8,
    region: BBox | None = None,
    *,
    threshold: float = 0.03,
) -> PhotometricChange:
    """Cheap lamp pre-check: did the region's brightness change more than exposure explains?

    The exposure gain is the ratio of median luminance after/before *outside* the region (the
    rest of the view); the region's luminance before is scaled by it and compared with after.
    Pixels clipped in both images (a bulb that stays on) count as unchanged.

    Args:
        before: (H, W, 3) uint8 RGB image before operating the switch.
        after: Same-size image after.
        region: Lamp box in pixel coordinates (full image when None, then without exposure
            compensation).
        threshold: Minimum ``|delta|`` (fraction of full scale) or ``changed_fraction`` for
            ``changed``.

    Returns:
        A :class:`PhotometricChange`.

    Raises:
        InvalidInputError: For non-RGB images, different sizes or a region outside the image.
    """
    b = check_rgb("before", before)
    a = check_rgb("after", after)
    if a.shape != b.shape:
        raise InvalidInputError(
            f"after: shape {a.shape} differs from before {b.shape}", argument="after"
        )
    thr = check_in_range("threshold", threshold, 0.0, 1.0)
    yb, ya = _luma(b), _luma(a)
    H, W = yb.shape
    mask = np.zeros((H, W), dtype=bool)
    if region is None:
        mask[:] = True
    else:
        if not isinstance(region, BBox):
            raise InvalidInputError(
                f"region: expected a BBox or None, got {type(region).__name__}", argument="region"
            )
        r = region.clip(W, H)
        x1, y1 = int(np.floor(r.x1)), int(np.floor(r.y1))
        x2, y2 = max(x1 + 1, int(np.ceil(r.x2))), max(y1 + 1, int(np.ceil(r.y2)))
        mask[y1:y2, x1:x2] = True
    outside = ~mask
    gain = 1.0
    if outside.sum() >= 16:
        mb, ma = float(np.median(yb[outside])), float(np.median(ya[outside]))
        if mb > 1e-3:
            gain = float(np.clip(ma / mb, 0.25, 4.0))
    before_r, after_r = yb[mask], ya[mask]
    diff = after_r - np.clip(before_r * gain, 0.0, 1.0)
    # pixels clipped in both images (a lamp that stays on) carry no evidence of change
    diff[(before_r >= _SATURATED) & (after_r >= _SATURATED)] = 0.0
    delta = float(diff.mean())
    frac = float(np.mean(np.abs(diff) > 0.1))
    changed = abs(delta) >= thr or frac >= max(thr, 1e-9)
    return PhotometricChange(delta=delta, changed_fraction=frac, gain=gain, changed=bool(changed))


def query_state_change(
    client: VLMClient,
    before: ImageU8,
    after: ImageU8,
    *,
    region: BBox | None = None,
    config: StateChangeConfig = _STATE_CHANGE,
) -> StateChangeQuery:
    """Ask ``client`` whether a lamp changed between ``before`` and ``after`` (one image pair).

    Args:
        client: Any :class:`~spotlight.affordance.VLMClient`.
        before: (H, W, 3) uint8 RGB view of the lamp before operating a switch.
        after: The same view after.
        region: Optional lamp box (pixels), used by the photometric pre-check; when given, the
            pre-check runs (and is returned) even with ``config.precheck`` off.
        config: Prompt variant, structured output, re-asks and the pre-check (see
            :class:`StateChangeConfig`).

    Returns:
        A :class:`StateChangeQuery`: ``.change`` is exactly one :class:`StateChange`, with the
        raw answers and the pre-check.

    Raises:
        InvalidInputError: For bad images or a ``config`` that is not a
            :class:`StateChangeConfig`.
        VLMResponseError: If the last answer is unusable.
    """
    cfg = check_config(config, StateChangeConfig)
    b = check_rgb("before", before)
    a = check_rgb("after", after)
    photo = None
    if cfg.precheck or region is not None:
        photo = photometric_change(b, a, region, threshold=cfg.precheck_threshold)
        if cfg.precheck and not photo.changed:
            logger.debug("photometric pre-check: no change (delta %.4f); VLM skipped", photo.delta)
            return StateChangeQuery(StateChange(change="no_change"), (), photo)
    schema = StateChange.json_schema() if cfg.structured else None
    change, answers, _ = _ask(
        client, state_change_prompt(cfg.variant), [b, a], schema, parse_state_change, cfg.max_reasks
    )
    return StateChangeQuery(change, answers, photo)


def crop_image(rgb: ImageU8, bbox: BBox, *, margin: float = 0.1) -> ImageU8:
    """Cut ``bbox`` (grown by ``margin`` × its size on each side, clipped) out of ``rgb``.

    Args:
        rgb: (H, W, 3) uint8 RGB image.
        bbox: Box in its pixel coordinates.
        margin: Fraction of the box size added on every side (the authors used 0).

    Returns:
        (h, w, 3) uint8 RGB copy.

    Raises:
        InvalidInputError: For a bad image, box or margin.
    """
    img = check_rgb("rgb", rgb)
    if not isinstance(bbox, BBox):
        raise InvalidInputError(
            f"bbox: expected a BBox, got {type(bbox).__name__}", argument="bbox"
        )
    m = check_in_range("margin", margin, 0.0, 10.0)
    H, W = img.shape[:2]
    try:
        grown = BBox(
            bbox.x1 - m * bbox.width,
            bbox.y1 - m * bbox.height,
            bbox.x2 + m * bbox.width,
            bbox.y2 + m * bbox.height,
        )
    except InvalidInputError as exc:  # overflow of a huge box: name the caller's argument
        raise InvalidInputError(
            f"bbox: {bbox} grown by margin {m:g} is not a usable box: {exc}", argument="bbox"
        ) from exc
    b = grown.clip(W, H)
    x1, y1 = int(np.floor(b.x1)), int(np.floor(b.y1))
    x2, y2 = max(x1 + 1, int(np.ceil(b.x2))), max(y1 + 1, int(np.ceil(b.y2)))
    return img[y1:y2, x1:x2].copy()
