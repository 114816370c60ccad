from __future__ import annotations

import numpy as np
import pytest

from spotlight.errors import InvalidInputError
from spotlight.scene_graph import NodeKind, RegisterConfig, SceneGraph, SceneNode, register_switches
from spotlight.types import Detection

sim = pytest.importorskip("spotlight.sim")


class TruthDetector:
    """A detector that reads the renderer's ground-truth boxes (plus one false positive frame)."""

    def __init__(self, truths: dict[int, list[Detection]]) -> None:
        self.truths = truths

    def detect(self, rgb: np.ndarray) -> list[Detection]:
        return self.truths[hash(rgb.tobytes())]


@pytest.fixture(scope="module")
def scan() -> tuple[object, list[object], list[list[Detection]]]:
    world = sim.make_world("apartment", seed=0)
    K = sim.default_intrinsics(320, 240)
    rng = np.random.default_rng(0)
    frames, dets = [], []
    for sw_id in ("sw_kitchen", "sw_living_b", "sw_hall"):
        for yaw in (-20.0, 0.0, 20.0):
            T = sim.look_at_element(world, sw_id, distance=1.0, yaw_deg=yaw)
            out = sim.render(world, T, K, rng=rng)
            frames.append(out.frame)
            dets.append(
                [Detection(t.bbox, 0.9, 0, "light switch") for t in out.truth if t.kind == "switch"]
            )
    return world, frames, dets


def test_register_switches_from_frames(scan) -> None:  # type: ignore[no-untyped-def]
    world, frames, dets = scan
    g = SceneGraph()
    g.add_node(SceneNode("lamp", "lamp", [0, 0, 2]))
    added = register_switches(g, frames, detections=dets, progress=False)
    assert len(added) == 3  # one node per switch despite 3 views each
    truth = {s.element_id: s.pose for s in world.switches}
    for node in added:
        assert node.kind is NodeKind.SWITCH
        assert node.provenance == "switch_detection"
        assert node.attributes["n_detections"] == 3
        nearest = min(truth.values(), key=lambda p: float(np.linalg.norm(p.center - node.position)))
        assert float(np.linalg.norm(nearest.center - node.position)) < 0.05
        assert node.pose is not None
        assert node.pose.angle_to(nearest) < np.deg2rad(15)
    # running again adds nothing (duplicates of registered switches)
    assert register_switches(g, frames, detections=dets, progress=False) == []
    assert len(g.switches()) == 3


def test_register_with_detector_and_filters(scan) -> None:  # type: ignore[no-untyped-def]
    _, frames, dets = scan
    det = TruthDetector({hash(f.rgb.tobytes()): d for f, d in zip(frames, dets, strict=True)})
    g = SceneGraph()
    assert (
        len(
            register_switches(
                g, frames, det, config=RegisterConfig(estimate_poses=False), progress=False
            )
        )
        == 3
    )
    assert all(n.pose is None for n in g.switches())
    g2 = SceneGraph()
    assert (
        register_switches(
            g2, frames, detections=dets, config=RegisterConfig(min_score=0.95), progress=False
        )
        == []
    )
    assert (
        register_switches(
            g2, frames, detections=dets, config=RegisterConfig(class_ids=[3]), progress=False
        )
        == []
    )


def test_register_bad_input(scan) -> None:  # type: ignore[no-untyped-def]
    _, frames, dets = scan
    with pytest.raises(InvalidInputError) as err:
        register_switches(SceneGraph(), frames, progress=False)
    assert err.value.argument == "detector"
    with pytest.raises(InvalidInputError) as err:
        register_switches(SceneGraph(), frames, detections=dets[:2], progress=False)
    assert err.value.argument == "detections"
    with pytest.raises(InvalidInputError) as info:
        register_switches(
            SceneGraph(),
            frames,
            detections=dets,
            config={"min_score": 0.5},  # type: ignore[arg-type]
            progress=False,
        )
    assert info.value.argument == "config"


def test_register_custom_naming(scan) -> None:  # type: ignore[no-untyped-def]
    _, frames, dets = scan
    g = SceneGraph()
    cfg = RegisterConfig(label="switch", id_prefix="sw", estimate_poses=False, class_ids=(0,))
    added = register_switches(g, frames, detections=dets, config=cfg, progress=False)
    assert [n.id for n in added] == ["sw000", "sw001", "sw002"]
    assert {n.label for n in added} == {"switch"}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("min_score", -0.1),
        ("min_score", 1.5),
        ("min_score", float("nan")),
        ("cluster_distance", 0.0),
        ("min_cluster_size", 0),
        ("duplicate_distance", -0.01),
        ("class_ids", ["a"]),
        ("label", ""),
        ("nope", 1),
    ],
)
def test_register_config_rejects_impossible_values(field: str, value: object) -> None:
    with pytest.raises(InvalidInputError, match=field):
        RegisterConfig(**{field: value})  # type: ignore[arg-type]
