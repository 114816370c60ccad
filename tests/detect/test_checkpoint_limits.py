"""LoadLimits: each limit refuses a real checkpoint once set below what it holds, naming itself.

(The hostile files, run under a memory cap, are in tests/reliability/test_checkpoint_fuzz.py.)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from spotlight.detect import LoadLimits, YoloDetector, load_checkpoint
from spotlight.errors import CheckpointError, CheckpointFailure, InvalidInputError


@pytest.fixture(scope="module")
def small_st(tmp_path_factory: pytest.TempPathFactory) -> Path:
    det = YoloDetector.from_config(scale="n", nc=1, names=["a"], width=0.0625, depth=0.1, seed=0)
    return det.save(tmp_path_factory.mktemp("lim") / "small.safetensors", half=True)


def test_defaults_load_the_real_checkpoints(fixture_pt: Path, small_st: Path) -> None:
    assert load_checkpoint(fixture_pt, limits=LoadLimits()).names == ["light_switch"]
    assert YoloDetector.from_checkpoint(small_st, limits=LoadLimits()).names == ["a"]


@pytest.mark.parametrize(
    ("field", "value", "failure"),
    [
        ("max_total_bytes", 1 << 20, CheckpointFailure.ARCHIVE_LIMIT),
        ("max_member_bytes", 4096, CheckpointFailure.ARCHIVE_LIMIT),
        ("max_members", 100, CheckpointFailure.ARCHIVE_LIMIT),
        ("max_pickle_bytes", 10_000, CheckpointFailure.PICKLE_LIMIT),
        ("max_pickle_ops", 1000, CheckpointFailure.PICKLE_LIMIT),
        ("max_nesting_depth", 10, CheckpointFailure.PICKLE_LIMIT),
        ("max_tensor_dims", 2, CheckpointFailure.TENSOR_LIMIT),
        ("max_modules", 50, CheckpointFailure.MODEL_LIMIT),
        ("max_parameters", 1_000_000, CheckpointFailure.MODEL_LIMIT),
        ("max_layers", 10, CheckpointFailure.MODEL_LIMIT),
        ("max_blocks", 10, CheckpointFailure.MODEL_LIMIT),
        ("max_depth_multiple", 0.1, CheckpointFailure.MODEL_LIMIT),
        ("max_width_multiple", 0.1, CheckpointFailure.MODEL_LIMIT),
        ("max_channels", 512, CheckpointFailure.MODEL_LIMIT),
        ("max_reg_max", 8, CheckpointFailure.MODEL_LIMIT),
    ],
)
def test_each_pt_limit_names_itself(
    fixture_pt: Path, field: str, value: float, failure: CheckpointFailure
) -> None:
    with pytest.raises(CheckpointError) as err:
        YoloDetector.from_checkpoint(fixture_pt, limits=LoadLimits(**{field: value}))
    assert err.value.failure is failure
    assert f"LoadLimits.{field}" in str(err.value)


@pytest.mark.parametrize(
    ("field", "value", "failure"),
    [
        ("max_header_bytes", 1000, CheckpointFailure.METADATA_LIMIT),
        ("max_metadata_bytes", 100, CheckpointFailure.METADATA_LIMIT),
        ("max_nesting_depth", 1, CheckpointFailure.METADATA_LIMIT),
        ("max_parameters", 1000, CheckpointFailure.MODEL_LIMIT),
        ("max_blocks", 5, CheckpointFailure.MODEL_LIMIT),
    ],
)
def test_each_safetensors_limit_names_itself(
    small_st: Path, field: str, value: float, failure: CheckpointFailure
) -> None:
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(small_st, limits=LoadLimits(**{field: value}))
    assert err.value.failure is failure
    assert f"LoadLimits.{field}" in str(err.value)


def test_limits_are_a_frozen_validated_config() -> None:
    limits = LoadLimits()
    with pytest.raises(InvalidInputError) as err:
        LoadLimits(max_parameters=0)
    assert err.value.argument == "max_parameters"
    with pytest.raises(InvalidInputError) as err:
        LoadLimits(max_paramters=10)  # type: ignore[call-arg]
    assert err.value.argument == "max_paramters"
    with pytest.raises(InvalidInputError, match="frozen"):
        limits.max_parameters = 1  # type: ignore[misc]
    assert LoadLimits.model_validate(limits.model_dump()) == limits
