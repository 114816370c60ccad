"""WiringConfig: defaults, serialisation, and every impossible value named."""

from __future__ import annotations

import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.explore import WiringConfig, discover_wiring


def test_defaults_and_round_trip() -> None:
    cfg = WiringConfig()
    assert (cfg.strategy, cfg.margin, cfg.max_cycles, cfg.max_attempts) == ("verify", 3, 6, 2)
    assert cfg.precheck_threshold == 0.1
    assert cfg.crop_size_m is None
    assert WiringConfig.model_validate_json(cfg.model_dump_json()) == cfg
    with pytest.raises(InvalidInputError, match="frozen"):
        cfg.margin = 4  # type: ignore[misc]
    assert all(f.description for f in WiringConfig.model_fields.values())


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"strategy": "guess"}, "strategy"),
        ({"margin": 0}, "margin"),
        ({"margin": 2.5}, "margin"),
        ({"margin": True}, "margin"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"max_attempts": 0}, "max_attempts"),
        ({"crop_size_m": 0.0}, "crop_size_m"),
        ({"crop_size_m": float("nan")}, "crop_size_m"),
        ({"crop_scale": -1.0}, "crop_scale"),
        ({"crop_scale": float("inf")}, "crop_scale"),
        ({"min_crop_px": 0}, "min_crop_px"),
        ({"search_margin": -0.1}, "search_margin"),
        ({"precheck_threshold": 2.0}, "precheck_threshold"),
        ({"precheck_threshold": -0.5}, "precheck_threshold"),
        ({"prompt_variant": "short"}, "prompt_variant"),
        ({"progress": "yes"}, "progress"),
        ({"restore_lamps": 1}, "restore_lamps"),
        ({"journal": "x.jsonl"}, "journal"),  # per-call data, not policy
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_impossible_values_name_the_field(fields: dict[str, object], name: str) -> None:
    with pytest.raises(InvalidInputError, match=name) as exc:
        WiringConfig(**fields)  # type: ignore[arg-type]
    assert exc.value.argument == name


def test_discover_wiring_rejects_bad_precheck() -> None:
    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0)
    robot = sim.SimulatedRobot(world, sim.SimulatedRobotConfig(image_size=(160, 120)), seed=0)
    with pytest.raises(InvalidInputError, match="precheck_threshold"):
        discover_wiring(robot, graph, sim.SimulatedVLM(world), WiringConfig(precheck_threshold=2.0))
