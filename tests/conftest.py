"""Shared fixtures: a seeded rng and the read-only reference folders in ../shared; hypothesis profiles.

Hypothesis profiles: ``ci`` (loaded under ``CI=true``) is deterministic, with
``derandomize=True``, so a CI run draws the same examples every time and prints the blob to
reproduce a failure; ``dev`` (the local default) draws fresh examples, twice as many as
hypothesis' default, to find new failures. ``HYPOTHESIS_PROFILE`` picks one explicitly. A test's
own ``@settings(max_examples=...)`` keeps its count under either profile.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SPOTLIGHT_SHARED", REPO.parent / "shared"))
FIXTURES = SHARED / "fixtures" / "ultralytics"
DATASETS = SHARED / "datasets"

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", max_examples=200, deadline=None)
settings.load_profile(
    os.environ.get(
        "HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI", "").lower() == "true" else "dev"
    )
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def ultralytics_fixtures() -> Path:
    """../shared/fixtures/ultralytics, or skip with the reason."""
    if not FIXTURES.is_dir():
        pytest.skip(f"reference fixtures not found at {FIXTURES} (set SPOTLIGHT_SHARED)")
    return FIXTURES


@pytest.fixture(scope="session")
def switch_dataset() -> Path:
    """../shared/datasets/switch_detection, or skip with the reason."""
    path = DATASETS / "switch_detection"
    if not path.is_dir():
        pytest.skip(f"real switch photos not found at {path} (set SPOTLIGHT_SHARED)")
    return path
