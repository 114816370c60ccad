"""Shared fixtures: a seeded rng and the read-only reference folders in ../shared."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SPOTLIGHT_SHARED", REPO.parent / "shared"))
FIXTURES = SHARED / "fixtures" / "ultralytics"
DATASETS = SHARED / "datasets"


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
