"""Affordance: ask a VLM what a switch affords, parse the answer, map it to motion primitives.

The pieces (all re-exported here):

* :mod:`~spotlight.affordance.answers` — typed answers :class:`SwitchAffordance`, :class:`StateChange`;
* :mod:`~spotlight.affordance.parse` — :func:`parse_affordance`, :func:`parse_state_change`;
* :mod:`~spotlight.affordance.primitives` — :func:`motion_primitives`;
* :mod:`~spotlight.affordance.prompts` — the authors' prompts and improved defaults;
* :mod:`~spotlight.affordance.vlm` — :class:`VLMClient` Protocol, :class:`OpenAICompatibleClient`;
* :mod:`~spotlight.affordance.cache` — :class:`CachedVLMClient` (record / replay);
* :mod:`~spotlight.affordance.predict` — :func:`predict_affordance`, :func:`detect_state_change`,
  :func:`photometric_change`.

Examples:
    >>> from spotlight.affordance import parse_affordance, motion_primitives
    >>> from spotlight.types import ElementPose
    >>> aff = parse_affordance("push button switch, double, buttons side-by-side, top/bot push")
    >>> len(motion_primitives(aff, ElementPose([2.0, 0.0, 1.1], [-1.0, 0.0, 0.0])))
    4
"""

from __future__ import annotations

from spotlight.affordance import prompts
from spotlight.affordance.answers import (
    ARRANGEMENTS,
    CHANGES,
    SWITCH_TYPES,
    SYMBOL_HINTS,
    Arrangement,
    Change,
    StateChange,
    SwitchAffordance,
    SwitchType,
    SymbolHint,
)
from spotlight.affordance.cache import CachedVLMClient, CacheMode, cache_key
from spotlight.affordance.parse import parse_affordance, parse_state_change
from spotlight.affordance.predict import (
    AffordanceConfig,
    AffordanceQuery,
    PhotometricChange,
    StateChangeConfig,
    StateChangeQuery,
    crop_image,
    detect_state_change,
    photometric_change,
    predict_affordance,
    query_affordance,
    query_state_change,
)
from spotlight.affordance.primitives import (
    DEFAULT_OFFSET,
    MotionPrimitive,
    MotionType,
    motion_primitives,
)
from spotlight.affordance.vlm import (
    DEFAULT_BASE_URL,
    AsyncOpenAICompatibleClient,
    AsyncVLMClient,
    OpenAICompatibleClient,
    VLMClient,
    VLMClientConfig,
    VLMRequest,
    acomplete_many,
    complete_many,
)

__all__ = [
    "ARRANGEMENTS",
    "CHANGES",
    "DEFAULT_BASE_URL",
    "DEFAULT_OFFSET",
    "SWITCH_TYPES",
    "SYMBOL_HINTS",
    "AffordanceConfig",
    "AffordanceQuery",
    "Arrangement",
    "AsyncOpenAICompatibleClient",
    "AsyncVLMClient",
    "CacheMode",
    "CachedVLMClient",
    "Change",
    "MotionPrimitive",
    "MotionType",
    "OpenAICompatibleClient",
    "PhotometricChange",
    "StateChange",
    "StateChangeConfig",
    "StateChangeQuery",
    "SwitchAffordance",
    "SwitchType",
    "SymbolHint",
    "VLMClient",
    "VLMClientConfig",
    "VLMRequest",
    "acomplete_many",
    "cache_key",
    "complete_many",
    "crop_image",
    "detect_state_change",
    "motion_primitives",
    "parse_affordance",
    "parse_state_change",
    "photometric_change",
    "predict_affordance",
    "prompts",
    "query_affordance",
    "query_state_change",
]
