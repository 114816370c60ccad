"""Operate one switch of the simulated test rig with the full pipeline and print what happened.

python examples/operate_switch.py [SWITCH_INDEX]
"""

from __future__ import annotations

import sys

import spotlight as sl


def main(index: int = 1) -> None:
    world = sl.sim.make_world("test_rig", seed=0)
    robot = sl.sim.SimulatedRobot(world, seed=0)
    pipe = sl.Pipeline.default(vlm=sl.sim.SimulatedVLM(world, seed=0))
    base, T_gaze = sl.eval.robot_placement(world, 1.5, 0.0)
    robot.move_base(base)
    robot.move_camera(T_gaze)
    target = [e for e in world.elements if e.kind == "switch"][index]
    result = pipe.operate(robot, target.pose)
    print(
        f"{target.element_id}: success={result.success} failed_stage={result.failed_stage} {result.reason}"
    )
    if result.afford is not None:
        print("affordance:", result.afford.affordance)
        for p in result.afford.primitives:
            print(f"  {p.label}: {p.type.value} axis={p.axis.round(3)} origin={p.origin.round(3)}")
    print("timings [s]:", {k: round(v, 2) for k, v in result.timings_s.items()})


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
