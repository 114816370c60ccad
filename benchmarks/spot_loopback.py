"""The Spot adapter through the real SDK clients against the loopback Spot.

1. **CF operation of every rig switch** (the paper's CF: 1.5 m in front, 4 refinement views,
   box optimisation): ``Pipeline.operate`` on ``SpotRobot`` built from ``SpotClients.from_robot``
   of a ``bosdyn.client.Robot`` (``create_standard_sdk`` → ``create_robot`` → ``authenticate`` →
   ``time_sync``, ``LeaseClient.acquire``, ``power_on``) connected to a
   :class:`~spotlight.sim.SpotLoopback`, next to the simulator's own ``SimulatedRobot`` with the
   same pipeline, the same error model and the same seeds. Success: the pipeline says so, the
   eval's failure taxonomy finds nothing wrong, and every press or turn the arm made on the
   switch actuated it in the world (a rocker's two presses switch it on, then off).
2. **Press landing**: every press the loopback's arm made on a push button: in-plane distance of
   the jaw tip's contact point from the centre of the button it hit (truth; scoring only), for
   the single-button switches (where that centre is the switch's centre) and for all of them
   (multi-button switches aim at offsets the affordance estimates).
3. **Wiring discovery in the apartment**: ``discover_wiring`` through the same stack, its edges
   against the world's wiring (exact over all switches, and over the switches it operated).

Seeds: the stand-off (``PipelineConfig.stand_off=0.75``, see docs/spot.md) was chosen on rig
switch 0 with robot seed 0 (one attempt); the figures are on eval's per-attempt seeds
``[seed, switch, trial]`` with ``--seed 1`` by default and on apartment seeds 1.. (wiring).

Run: ``python benchmarks/spot_loopback.py [--trials 10] [--wiring-seeds 2] [--quick]``.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import time
from contextlib import contextmanager
from typing import Any

import numpy as np
from _common import print_table, write_result

os.environ.setdefault("OMP_NUM_THREADS", "1")
logger = logging.getLogger("spot_loopback")
STAND_OFF = 0.75
SINGLE = ("push_single", "push_black", "push_small")  # one button: its centre is the switch's


@contextmanager
def spot_robot(loopback: Any) -> Any:
    """A ``SpotRobot`` through the real SDK clients, lease held and motors on."""
    from bosdyn.client.lease import LeaseClient, LeaseKeepAlive

    from spotlight.robot.spot import SpotClients, SpotConfig, SpotRobot

    sdk_robot = loopback.connect()
    lease_client = sdk_robot.ensure_client(LeaseClient.default_service_name)
    lease_client.acquire()
    with LeaseKeepAlive(lease_client, must_acquire=False, return_at_exit=True):
        sdk_robot.power_on(timeout_sec=10)
        yield SpotRobot(SpotConfig(feedback_period_s=0.02), SpotClients.from_robot(sdk_robot))


def _pipeline(seed: int) -> Any:
    from spotlight.detect import YoloDetector
    from spotlight.eval._experiments import EXPERIMENTS
    from spotlight.pipeline import Pipeline, PipelineConfig
    from spotlight.sim import SimulatedVLM, make_world

    config = EXPERIMENTS["CF"].config(PipelineConfig(stand_off=STAND_OFF))
    return Pipeline(
        config, YoloDetector.default(), SimulatedVLM(make_world("test_rig", seed=seed), seed=seed)
    )


def press_errors(loopback: Any) -> list[float]:
    """In-plane distance (m) of each press on a push button from that button's centre."""
    from spotlight.geometry import orthonormal_basis

    out = []
    for c in loopback.contacts:
        if c.kind != "press" or not c.element_id:
            continue
        e = loopback.world.element(c.element_id)
        buttons = [b for b in getattr(e, "buttons", []) if b.action == "toggle"]
        if not buttons:
            continue
        lat, ver, _ = orthonormal_basis(np.asarray(e.normal))
        d = [np.asarray(b.center) - c.point for b in buttons]
        out.append(min(math.hypot(float(v @ lat), float(v @ ver)) for v in d))
    return out


def loopback_attempt(
    pipe: Any, index: int, trial: int, seed: int, *, config: Any = None
) -> dict[str, Any]:
    """One CF attempt on rig switch ``index`` through the loopback Spot."""
    from spotlight.eval._experiments import _believed_truth, _classify, robot_placement
    from spotlight.sim import SpotLoopback, make_world

    world = make_world("test_rig", seed=seed)
    element = [e for e in world.elements if e.kind == "switch"][index]
    before = [b.state for b in element.buttons]
    rng = np.random.default_rng([seed, index, trial])
    loopback = SpotLoopback(world, config=config, seed=int(rng.integers(2**31)))
    with loopback as loop, spot_robot(loop) as spot:
        base, T_gaze = robot_placement(world, 1.5, 0.0)
        spot.move_base(base)
        spot.move_camera(T_gaze)
        t0 = time.perf_counter()
        result = pipe.operate(spot, element.pose)
        wall = time.perf_counter() - t0
        failure, c_err, _, _ = _classify(
            _believed_truth(loop.simulated_robot, element), element, result
        )
        acts = [c for c in loop.contacts if c.element_id == element.element_id]
        # every press or turn on the switch actuated it (a rocker's two presses: on, then off)
        actuated = bool(acts) and all(c.status.value == "success" for c in acts)
        return {
            "model": element.model,
            "success": bool(result.success and failure is None and actuated),
            "failure": failure or ("" if actuated else "not actuated"),
            "actuations": [(c.kind, c.status.value, c.reason) for c in acts],
            "state_changed": [b.state for b in element.buttons] != before,
            "reason": result.reason,
            "center_error_m": c_err,
            "press_errors_m": press_errors(loop),
            "wall_s": wall,
        }


def _landing(errors: list[float]) -> dict[str, Any]:
    """Median, 95th percentile, max (mm) and the share within 5 mm of press landing errors."""
    if not errors:
        return {"presses": 0}
    mm = 1000 * np.asarray(errors)
    return {
        "presses": len(errors),
        "median_mm": float(np.median(mm)),
        "p95_mm": float(np.percentile(mm, 95)),
        "max_mm": float(mm.max()),
        "within_5mm": float(np.mean(mm <= 5.0)),
    }


def _wilson(k: int, n: int) -> tuple[float, float]:
    from spotlight.eval._stats import wilson_interval

    return wilson_interval(k, n)


def bench_cf(trials: int, seed: int, switches: list[int]) -> dict[str, Any]:
    """CF on the rig: the loopback Spot and the simulator's robot, same pipeline and seeds."""
    from spotlight.eval._experiments import EXPERIMENTS, run_attempt

    pipe = _pipeline(seed)
    spec = EXPERIMENTS["CF"]
    loop_rows, sim_ok = [], []
    for k in switches:
        for t in range(trials):
            sim_ok.append(run_attempt(pipe, spec, k, t, seed=seed).success)
            row = loopback_attempt(pipe, k, t, seed)
            loop_rows.append(row)
            logger.info("switch %d trial %d: %s %s", k, t, row["success"], row["failure"])
    n = len(loop_rows)
    ok = sum(r["success"] for r in loop_rows)
    presses = [e for r in loop_rows for e in r["press_errors_m"]]
    single = [e for r in loop_rows if r["model"] in SINGLE for e in r["press_errors_m"]]
    per_model: dict[str, list[bool]] = {}
    for r in loop_rows:
        per_model.setdefault(r["model"], []).append(r["success"])
    return {
        "trials_per_switch": trials,
        "seed": seed,
        "stand_off_m": STAND_OFF,
        "loopback": {
            "n": n,
            "success_rate": ok / n,
            "wilson95": _wilson(ok, n),
            "per_switch": {m: sum(v) / len(v) for m, v in sorted(per_model.items())},
            "failures": [
                (r["model"], r["failure"], r["reason"]) for r in loop_rows if not r["success"]
            ],
            "operate_wall_s_median": float(np.median([r["wall_s"] for r in loop_rows])),
        },
        "simulated_robot": {
            "n": len(sim_ok),
            "success_rate": sum(sim_ok) / len(sim_ok),
            "wilson95": _wilson(sum(sim_ok), len(sim_ok)),
        },
        "press_landing_single_button": _landing(single),
        "press_landing_every_push_button": _landing(presses),
    }


@contextmanager
def recorded_sim_presses() -> Any:
    """Record where the simulator's own robot's pushes meet the casing plane (true frame, m)."""
    from spotlight.geometry import orthonormal_basis
    from spotlight.sim import _robot
    from spotlight.sim._physics import _nearest

    errors: list[tuple[str, float]] = []
    original = _robot.push

    def push(world: Any, origin: Any, motion: Any, *, tolerance_deg: float) -> Any:
        e, _ = _nearest(world, origin, 0.15)
        buttons = [b for b in getattr(e, "buttons", []) if b.action == "toggle"]
        if buttons:
            lat, ver, n = orthonormal_basis(np.asarray(e.normal))
            q = origin + float((np.asarray(e.center) - origin) @ n) / float(motion @ n) * motion
            d = min(
                math.hypot(float((b.center - q) @ lat), float((b.center - q) @ ver))
                for b in buttons
            )
            errors.append((e.model, d))
        return original(world, origin, motion, tolerance_deg=tolerance_deg)

    _robot.push = push
    try:
        yield errors
    finally:
        _robot.push = original


def bench_landing(trials: int, seed: int) -> dict[str, Any]:
    """Press landing on the single-button switches: SimulatedRobot vs loopback, and an ideal loopback."""
    from spotlight.eval._experiments import EXPERIMENTS, run_attempt
    from spotlight.sim import SimulatedRobotConfig

    pipe = _pipeline(seed)
    indices = [k for k, m in enumerate(_rig_models()) if m in SINGLE]
    with recorded_sim_presses() as sim_errors:
        for k in indices:
            for t in range(trials):
                run_attempt(pipe, EXPERIMENTS["CF"], k, t, seed=seed)
    ideal = SimulatedRobotConfig(
        localization_noise=0.0, heading_noise_deg=0.0, arm_position_noise=0.0,
        arm_rotation_noise_deg=0.0, gripper_noise=0.0,
    )  # fmt: skip
    ideal_errors = [
        e
        for k in indices
        for t in range(trials)
        for e in loopback_attempt(pipe, k, t, seed, config=ideal)["press_errors_m"]
    ]
    return {
        "switches": [_rig_models()[k] for k in indices],
        "trials": trials,
        "simulated_robot_default_errors": _landing([e for _, e in sim_errors]),
        "loopback_ideal_robot": _landing(ideal_errors),
    }


def _rig_models() -> list[str]:
    from spotlight.sim import make_world

    return [e.model for e in make_world("test_rig").elements if e.kind == "switch"]


def wiring_run(
    seed: int, switch_ids: list[str] | None = None, strategy: str | None = None
) -> dict[str, Any]:
    """``discover_wiring`` in the apartment (world ``seed``) through the loopback Spot."""
    from spotlight import sim
    from spotlight.explore import WiringConfig, discover_wiring

    world = sim.make_world("apartment", seed=seed)
    graph = sim.initial_scene_graph(world, seed=seed)
    vlm = sim.SimulatedVLM(world, seed=seed)
    t0 = time.perf_counter()
    with sim.SpotLoopback(world, seed=seed) as loop, spot_robot(loop) as spot:
        extra = {} if strategy is None else {"strategy": strategy}
        cfg = WiringConfig(progress=False, **extra)
        rep = discover_wiring(spot, graph, vlm, cfg, switch_ids=switch_ids)
    operated = {r.switch_id for r in rep.interactions if r.ok}
    truth = {e for e in world.wiring if switch_ids is None or e[0] in switch_ids}
    reach_truth = {e for e in truth if e[0] in operated}
    return {
        "seed": seed,
        "strategy": cfg.strategy,
        "edges": sorted(rep.edges),
        "truth": sorted(truth),
        "exact": rep.edges == truth,
        "exact_reachable": rep.edges == reach_truth,
        "never_operated": sorted({e[0] for e in truth} - operated),
        "failed_interactions": [
            (r.switch_id, r.status.value, r.reason) for r in rep.interactions if not r.ok
        ],
        "robot_actions": rep.robot_actions,
        "presses": len(loop.contacts),
        "wall_s": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print its tables and write ``results/spot_loopback.json``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=10, help="CF attempts per rig switch")
    p.add_argument("--seed", type=int, default=1, help="eval seed of the CF attempts")
    p.add_argument("--wiring-seeds", type=int, default=2, help="apartment seeds 1..N")
    p.add_argument("--quick", action="store_true", help="1 trial of 3 switches, 1 apartment")
    p.add_argument(
        "--landing", action="store_true",
        help="only the press-landing comparison (results/spot_loopback_landing.json)",
    )  # fmt: skip
    p.add_argument("--wiring-only", action="store_true", help="only discover_wiring")
    p.add_argument("--strategy", default=None, help="WiringConfig.strategy (default: its default)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for name in ("spotlight", "bosdyn"):
        logging.getLogger(name).setLevel(logging.WARNING)
    import torch

    torch.set_num_threads(1)
    if args.wiring_only:
        runs = [wiring_run(s, strategy=args.strategy) for s in range(1, args.wiring_seeds + 1)]
        print(runs)
        print(f"wrote {write_result(f'spot_loopback_wiring_{args.strategy}', {'wiring': runs})}")
        return 0
    if args.landing:
        landing = bench_landing(args.trials, args.seed)
        print(landing)
        print(f"wrote {write_result('spot_loopback_landing', landing)}")
        return 0
    switches = [0, 4, 5] if args.quick else list(range(9))
    trials = 1 if args.quick else args.trials
    figures: dict[str, Any] = {"cf": bench_cf(trials, args.seed, switches)}
    cf = figures["cf"]
    print_table(
        [
            {
                "robot": "loopback Spot (SDK)",
                **{k: cf["loopback"][k] for k in ("n", "success_rate")},
            },
            {
                "robot": "SimulatedRobot",
                **{k: cf["simulated_robot"][k] for k in ("n", "success_rate")},
            },
        ],
        title="CF on the test rig",
    )
    print("press landing, single-button switches:", cf["press_landing_single_button"])
    print("press landing, every push button:", cf["press_landing_every_push_button"])
    n_w = 1 if args.quick else args.wiring_seeds
    figures["wiring"] = [wiring_run(s) for s in range(1, n_w + 1)]
    print_table(
        [
            {k: w[k] for k in ("seed", "exact", "exact_reachable", "robot_actions", "wall_s")}
            for w in figures["wiring"]
        ],
        title="discover_wiring in the apartment",
    )
    path = write_result("spot_loopback", figures)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
