"""``WiringConfig``: every policy setting of :func:`~spotlight.explore.discover_wiring`."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from spotlight._config import FrozenConfig
from spotlight.explore._records import Strategy

__all__ = ["PromptVariant", "WiringConfig"]

#: Which state-change prompt of :func:`spotlight.affordance.state_change_prompt`.
PromptVariant = Literal["default", "paper"]


class WiringConfig(FrozenConfig):
    """How :func:`~spotlight.explore.discover_wiring` explores (the per-call data are arguments).

    Every impossible value raises :class:`~spotlight.errors.InvalidInputError` naming the field.

    Example:
        >>> WiringConfig(strategy="single", progress=False).margin
        3
    """

    strategy: Strategy = Field(
        "verify",
        description=(
            '"single" (the paper\'s: every primitive once, every lamp asked once) or "verify" '
            "(re-toggle until the votes of each (primitive, lamp) differ by `margin`)"
        ),
    )
    margin: int = Field(
        3, ge=1, le=100, strict=True, description='vote margin that decides a pair under "verify"'
    )
    max_cycles: int = Field(
        6,
        ge=1,
        le=1000,
        strict=True,
        description=(
            'at most this many passes over a switch\'s primitives under "verify"; pairs still '
            "undecided then go by the majority (ties: no edge)"
        ),
    )
    max_attempts: int = Field(
        2,
        ge=1,
        le=100,
        strict=True,
        description=(
            "tries per operation before it is recorded as failed and skipped "
            "(`unreachable` is not retried)"
        ),
    )
    restore_lamps: bool = Field(
        False,
        strict=True,
        description=(
            "at the end, re-press primitives so that every lamp is back in its initial state "
            "(from the learned effects)"
        ),
    )
    update_graph: bool = Field(
        True,
        strict=True,
        description="add `controls` edges with evidence and set lamp states in the graph",
    )
    crop_size_m: float | None = Field(
        None,
        gt=0.0,
        le=20.0,
        allow_inf_nan=False,
        description=(
            "side of the square cropped around the lamp for the VLM, metres at the lamp; None: "
            "`crop_scale` x the largest side of the lamp node's box (0.8 m without a box)"
        ),
    )
    crop_scale: float = Field(
        1.6,
        gt=0.0,
        le=20.0,
        allow_inf_nan=False,
        description="crop side as a multiple of the lamp box's largest side (see `crop_size_m`)",
    )
    min_crop_px: int = Field(
        48, ge=1, le=4096, strict=True, description="smallest crop side, pixels"
    )
    search_margin: float = Field(
        0.25,
        ge=0.0,
        le=2.0,
        allow_inf_nan=False,
        description=(
            "residual localisation drift allowed around the lamp's box when looking for its "
            "glow and measuring exposure, metres"
        ),
    )
    precheck_threshold: float | None = Field(
        0.1,
        ge=0.0,
        le=1.0,
        allow_inf_nan=False,
        description=(
            "threshold of the photometric pre-check of `affordance.query_state_change` on the exposure-matched crops: below "
            'it the lamp counts as unchanged without a VLM call (verdict source "photometric"); '
            "None asks the VLM about every lamp"
        ),
    )
    correct_drift: bool = Field(
        True,
        strict=True,
        description=(
            "estimate the robot's localisation drift from the switches it re-finds "
            "(`DriftCorrection`) and command, and read frames, in the map frame"
        ),
    )
    prompt_variant: PromptVariant = Field(
        "default",
        description="state-change prompt: `affordance.prompts.state_change_prompt(variant)`",
    )
    progress: bool = Field(True, strict=True, description="show a progress bar over the switches")
