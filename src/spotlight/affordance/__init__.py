"""Affordance: ask a VLM what a switch affords, parse the answer, map it to motion primitives.

Everything public is exported here (the submodules are private):

* operators, each ``op(data, config=OpConfig()) -> result``: :func:`predict_affordance`
  (:class:`AffordanceConfig` → :class:`AffordanceQuery`, ``.affordance``) and
  :func:`query_state_change` (:class:`StateChangeConfig` → :class:`StateChangeQuery`,
  ``.change``); the photometric lamp pre-check :func:`photometric_change`; :func:`crop_image`;
* typed answers :class:`SwitchAffordance`, :class:`StateChange` and the pure parsers
  :func:`parse_affordance`, :func:`parse_state_change`;
* :func:`motion_primitives` (answer + pose → :class:`~spotlight.types.MotionPrimitive` list);
* the prompts: the authors' verbatim (``PAPER_*``) and the improved defaults;
* transport: the :class:`VLMClient` Protocol, :class:`OpenAICompatibleClient` (and its async
  twin), :class:`CachedVLMClient` (record / replay), batch helpers.

Examples:
    >>> from spotlight.affordance import parse_affordance, motion_primitives
    >>> from spotlight.types import ElementPose
    >>> aff = parse_affordance("push button switch, double, buttons side-by-side, top/bot push")
    >>> len(motion_primitives(aff, ElementPose([2.0, 0.0, 1.1], [-1.0, 0.0, 0.0])))
    4
"""

from __future__ import annotations

from spotlight.affordance._answers import StateChange, SwitchAffordance
from spotlight.affordance._cache import CachedVLMClient
from spotlight.affordance._parse import parse_affordance, parse_state_change
from spotlight.affordance._predict import (
    AffordanceConfig,
    AffordanceQuery,
    StateChangeConfig,
    StateChangeQuery,
    crop_image,
    predict_affordance,
    query_state_change,
)
from spotlight.affordance._primitives import motion_primitives
from spotlight.affordance._prompts import affordance_prompt, state_change_prompt
from spotlight.affordance._vlm import (
    AsyncOpenAICompatibleClient,
    OpenAICompatibleClient,
    VLMClient,
    VLMClientConfig,
)

__all__ = [
    "AffordanceConfig",
    "AffordanceQuery",
    "AsyncOpenAICompatibleClient",
    "CachedVLMClient",
    "OpenAICompatibleClient",
    "StateChange",
    "StateChangeConfig",
    "StateChangeQuery",
    "SwitchAffordance",
    "VLMClient",
    "VLMClientConfig",
    "affordance_prompt",
    "crop_image",
    "motion_primitives",
    "parse_affordance",
    "parse_state_change",
    "predict_affordance",
    "query_state_change",
    "state_change_prompt",
]
