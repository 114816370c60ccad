"""Write the example notebooks from the cell sources below (run after editing them)."""

from __future__ import annotations

from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent

NOTEBOOKS: dict[str, list[tuple[str, str]]] = {
    "01_detect_and_refine.ipynb": [
        (
            "md",
            "# Detect and refine light switches in an image\n\nThe packaged default detector finds switches; `refine_bbox` snaps each box onto the casing. We use a frame rendered by the simulator so the notebook runs anywhere; any RGB image works the same way.",
        ),
        (
            "code",
            "import numpy as np\nimport spotlight as sl\n\nworld = sl.sim.make_world('test_rig', seed=0)\nK = sl.sim.default_intrinsics(640, 480)\nT = sl.sim.look_at_element(world, world.elements[1].element_id, distance=0.7)\nout = sl.sim.render(world, T, K, rng=np.random.default_rng(0))\nrgb = out.frame.rgb\nrgb.shape",
        ),
        (
            "code",
            "det = sl.detect.YoloDetector.default()\ndets = det.detect(rgb, conf=0.25)\n[(d.label, round(d.score, 2), d.bbox) for d in dets]",
        ),
        (
            "code",
            "truth = {t.element_id: t.bbox for t in out.truth}\nfor d in dets:\n    refined = sl.bbox_refine.refine_bbox(rgb, d.bbox).box\n    best = max(truth.values(), key=lambda b: b.iou(d.bbox))\n    print(f'IoU to truth: detector {d.bbox.iou(best):.3f} -> refined {refined.iou(best):.3f}')",
        ),
        (
            "code",
            "pose = sl.pose.estimate_pose(out.frame, sl.bbox_refine.refine_bbox(rgb, dets[0].bbox).box).pose if dets else None\npose",
        ),
    ],
    "02_pipeline_in_simulation.ipynb": [
        (
            "md",
            "# The full pipeline in simulation\n\nLocate a switch from a coarse look, refine its pose from close-up views, ask the (simulated) VLM what it affords, and operate it.",
        ),
        (
            "code",
            "import spotlight as sl\n\nworld = sl.sim.make_world('test_rig', seed=0)\nrobot = sl.sim.SimulatedRobot(world, seed=0)\npipe = sl.Pipeline.default(vlm=sl.sim.SimulatedVLM(world, seed=0))\nbase, T = sl.eval.robot_placement(world, 1.5, 0.0)\nrobot.move_base(base), robot.move_camera(T)",
        ),
        (
            "code",
            "target = world.elements[1]\nresult = pipe.operate(robot, target.pose)\nresult.success, result.failed_stage, result.reason",
        ),
        (
            "code",
            "if result.afford is not None:\n    print(result.afford.affordance)\n    for p in result.afford.primitives:\n        print(p.label, p.type.value, p.axis.round(3), p.origin.round(3))\n{k: round(v, 2) for k, v in result.timings_s.items()}",
        ),
        (
            "code",
            "res = sl.eval.run_experiment('CF', trials=1, switches=[0, 1], progress=False)\nres.success_rate, res.ci95, res.failures",
        ),
    ],
    "03_wiring_discovery.ipynb": [
        (
            "md",
            "# Learning which switch controls which lamp\n\nThe robot operates every switch and asks the VLM, lamp by lamp, whether it changed. Here in the simulated apartment, with the scene graph a scan would give (switch poses and primitives known, wiring hidden).",
        ),
        (
            "code",
            "import spotlight as sl\n\nworld = sl.sim.make_world('apartment', seed=0)\nrobot_config = sl.sim.SimulatedRobotConfig(localization_noise=0.0, image_size=(320, 240))\nrobot = sl.sim.SimulatedRobot(world, robot_config, seed=0)\nvlm = sl.sim.SimulatedVLM(world, seed=0)\ngraph = sl.sim.initial_scene_graph(world, seed=0)\nlen(graph.switches()), len(graph.lamps())",
        ),
        (
            "code",
            "config = sl.explore.WiringConfig(strategy='single', progress=False)\nreport = sl.explore.discover_wiring(robot, graph, vlm, config)\nsorted(report.edges)",
        ),
        ("code", "report.scores(world.wiring), report.robot_actions, report.vlm_calls"),
    ],
}


def main() -> None:
    for name, cells in NOTEBOOKS.items():
        nb = nbformat.v4.new_notebook()
        nb.cells = [
            nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src)
            for kind, src in cells
        ]
        nb.metadata["kernelspec"] = {
            "name": "python3",
            "display_name": "Python 3",
            "language": "python",
        }
        nbformat.write(nb, HERE / name)
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
