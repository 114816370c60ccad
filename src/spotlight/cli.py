"""The ``spotlight`` command: ``demo``, ``eval``, ``detect``, ``refine``, ``train``, ``val``, ``export``, ``spot check``.

User errors (bad arguments, missing files, invalid configs) exit with status 2 and a one-line
message; everything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from spotlight._version import __version__
from spotlight.errors import SpotlightError

__all__ = [
    "main",
]

logger = logging.getLogger("spotlight")

Handler = Callable[[argparse.Namespace], int]


def _init_logging(verbose: int) -> None:
    level = logging.WARNING - 10 * min(verbose, 2)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("spotlight")
    root.addHandler(handler)
    root.setLevel(level)


def _read_rgb(path: Path) -> Any:
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise SpotlightError(f"cannot read image {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _load_detector(weights: str | None) -> Any:
    from spotlight.detect import YoloDetector

    return YoloDetector.default() if weights is None else YoloDetector.from_checkpoint(weights)


# -- commands ------------------------------------------------------------------------------------
def _cmd_demo(args: argparse.Namespace) -> int:
    from spotlight.eval import run_demo

    detector = None if args.weights is None else _load_detector(args.weights)
    summary = run_demo(
        Path(args.out),
        seed=args.seed,
        detector=detector,
        progress=not args.quiet,
        fresh=args.fresh,
    )
    print(json.dumps(summary, indent=2))
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    from spotlight.eval import EXPERIMENTS, run_experiment
    from spotlight.eval._report import format_table, save_figure

    names = args.experiments or list(EXPERIMENTS)
    results = [
        run_experiment(
            n,
            trials=args.trials,
            seed=args.seed,
            workers=args.workers,
            box_noise=args.box_noise,
            progress=not args.quiet,
        )
        for n in names
    ]
    print(format_table(results))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "experiments.json").write_text(json.dumps([r.summary() for r in results], indent=2))
        save_figure(results, out / "pipeline_evaluation.png")
        print(f"wrote {out / 'experiments.json'} and {out / 'pipeline_evaluation.png'}")
    return 0


def _cmd_detect(args: argparse.Namespace) -> int:
    import cv2

    det = _load_detector(args.weights)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    records = {}
    for path in map(Path, args.images):
        rgb = _read_rgb(path)
        dets = det.detect(rgb, conf=args.conf, iou=args.iou, imgsz=args.imgsz)
        records[str(path)] = [
            {
                "xyxy": d.bbox.xyxy().round(2).tolist(),
                "score": round(d.score, 4),
                "class_id": d.class_id,
                "label": d.label,
            }
            for d in dets
        ]
        drawn = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
        for d in dets:
            x1, y1, x2, y2 = (round(float(v)) for v in d.bbox.xyxy())
            cv2.rectangle(drawn, (x1, y1), (x2, y2), (0, 0, 255), 2)
            cv2.putText(
                drawn,
                f"{d.label} {d.score:.2f}",
                (x1, max(12, y1 - 4)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                (0, 0, 255),
                1,
            )
        cv2.imwrite(str(out / f"{path.stem}_det.png"), drawn)
        print(f"{path}: {len(dets)} detections")
    (out / "detections.json").write_text(json.dumps(records, indent=2))
    return 0


def _cmd_refine(args: argparse.Namespace) -> int:
    from spotlight.bbox_refine import RefineConfig, refine_bbox
    from spotlight.types import BBox

    rgb = _read_rgb(Path(args.image))
    box = refine_bbox(rgb, BBox(*args.box), config=RefineConfig(method=args.method)).box
    print(json.dumps({"input": list(args.box), "refined": box.xyxy().round(2).tolist()}))
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from spotlight.detect.train import TrainConfig, train
    from spotlight.errors import InvalidInputError

    try:
        config = TrainConfig(epochs=args.epochs, imgsz=args.imgsz, batch=args.batch, seed=args.seed)
    except InvalidInputError as exc:
        raise InvalidInputError(f"--{exc.argument}: {exc}", argument=exc.argument) from exc
    result = train(args.data, config, model=args.model, out_dir=args.out)
    print(result)
    return 0


def _cmd_val(args: argparse.Namespace) -> int:
    from spotlight.detect import evaluate

    metrics = evaluate(_load_detector(args.weights), args.data, imgsz=args.imgsz, split=args.split)
    print(metrics)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    det = _load_detector(args.weights)
    path = det.export_onnx(args.out, imgsz=args.imgsz)
    print(f"wrote {path}")
    return 0


# -- spot check ----------------------------------------------------------------------------------
class _NoVLM:
    """The check never asks a VLM; ``Pipeline.observe`` does not either."""

    def complete(
        self, prompt: str, images: Sequence[Any], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        raise SpotlightError("spot check does not use a VLM")


def _spot_credentials() -> tuple[str, str]:
    import os

    user = os.environ.get("BOSDYN_CLIENT_USERNAME", "")
    password = os.environ.get("BOSDYN_CLIENT_PASSWORD", "")
    if not user or not password:
        raise SpotlightError("set BOSDYN_CLIENT_USERNAME and BOSDYN_CLIENT_PASSWORD")
    return user, password


def _write_frame(out: Path, frame: Any, spot: Any) -> None:
    """``hand_rgb.png``, ``hand_depth_mm.png`` (uint16 mm) and ``hand_frame.json``."""
    import cv2
    import numpy as np

    out.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out / "hand_rgb.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    depth_mm = np.nan_to_num(frame.depth * 1000.0).clip(0, 65535).astype(np.uint16)
    cv2.imwrite(str(out / "hand_depth_mm.png"), depth_mm)
    K = frame.intrinsics
    record = {
        "world_frame": spot.config.world_frame,
        "intrinsics": {
            "fx": K.fx,
            "fy": K.fy,
            "cx": K.cx,
            "cy": K.cy,
            "width": K.width,
            "height": K.height,
        },
        "T_world_camera": frame.T_world_camera.matrix.tolist(),
        "T_hand_camera": None if spot.T_hand_camera is None else spot.T_hand_camera.matrix.tolist(),
        "timestamp": frame.timestamp,
    }
    (out / "hand_frame.json").write_text(json.dumps(record, indent=2))


def _spot_pose(frame: Any, args: argparse.Namespace) -> list[dict[str, Any]]:
    """Detect switches in the frame and estimate each one's pose (``Pipeline.observe``)."""
    from spotlight.pipeline import Pipeline, PipelineConfig

    pipe = Pipeline(PipelineConfig(), _load_detector(args.weights), _NoVLM())
    _, candidates = pipe.observe(frame)
    return [
        {
            "label": c.detection.label,
            "score": round(c.detection.score, 4),
            "box": c.bbox.xyxy().round(1).tolist(),
            "center": c.pose.center.round(4).tolist(),
            "normal": c.pose.normal.round(4).tolist(),
        }
        for c in candidates
    ]


def _spot_move(robot: Any, spot: Any) -> None:
    """With ``--move``: take the lease, power on, stand, stow the arm, sit and power off."""
    from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
    from bosdyn.client.robot_command import RobotCommandClient, blocking_stand

    lease_client = robot.ensure_client(LeaseClient.default_service_name)
    with LeaseKeepAlive(lease_client, must_acquire=True, return_at_exit=True):
        robot.power_on(timeout_sec=20)
        blocking_stand(robot.ensure_client(RobotCommandClient.default_service_name), timeout_sec=10)
        print(f"stand: ok; stow: {spot.stow().status.value}")
        robot.power_off(cut_immediately=False, timeout_sec=20)
        print("powered off")


def _cmd_spot_check(args: argparse.Namespace) -> int:
    from spotlight.robot import HAND_CAMERA
    from spotlight.robot.spot import SpotClients, SpotConfig, SpotRobot, connect_spot

    config = SpotConfig.from_file(args.config) if args.config else SpotConfig()
    user, password = _spot_credentials()
    cert = Path(args.cert).read_bytes() if args.cert else None
    robot = connect_spot(args.hostname, username=user, password=password, port=args.port, cert=cert)
    print(f"authenticated to {args.hostname}; time sync established")
    spot = SpotRobot(config, SpotClients.from_robot(robot))
    names = sorted(src.name for src in spot.clients.image.list_image_sources())
    print(f"image sources ({len(names)}): {', '.join(names)}")
    wanted = config.cameras[HAND_CAMERA]
    missing = [n for n in (wanted.color, wanted.depth) if n not in names]
    if missing:
        raise SpotlightError(f"the robot has no image source {missing}; is an arm attached?")
    frame = spot.capture(HAND_CAMERA)
    out = Path(args.out)
    _write_frame(out, frame, spot)
    print(f"hand frame {frame.intrinsics.width}x{frame.intrinsics.height} written to {out}")
    if not args.no_detect:
        poses = _spot_pose(frame, args)
        (out / "switches.json").write_text(json.dumps(poses, indent=2))
        for p in poses:
            print(
                f"switch {p['label']} at {p['center']} normal {p['normal']} ({config.world_frame})"
            )
        if not poses:
            print("no switch in view")
    if args.move:
        _spot_move(robot, spot)
    else:
        print("moved nothing (pass --move to stand, stow the arm and power off)")
    return 0


# -- parser --------------------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="spotlight",
        description="Find, understand and operate light switches, doors and drawers.",
    )
    p.add_argument("--version", action="version", version=f"spotlight {__version__}")
    p.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)"
    )
    sub = p.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="run the whole job in the simulated apartment")
    demo.add_argument(
        "--out", default="spotlight-demo", help="output folder (default: %(default)s)"
    )
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument(
        "--weights", default=None, help="detector weights (default: the packaged model)"
    )
    demo.add_argument("--quiet", action="store_true", help="no progress output")
    demo.add_argument(
        "--fresh",
        action="store_true",
        help="start over: delete an earlier run's state in --out (default: resume it)",
    )
    demo.set_defaults(handler=_cmd_demo)

    ev = sub.add_parser("eval", help="the paper's experiments (Table II) in simulation")
    ev.add_argument("experiments", nargs="*", help="CF CA FA CF-NBB CF-2R CF-1R (default: all)")
    ev.add_argument("--trials", type=int, default=10, help="attempts per switch (paper: 10)")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--workers", type=int, default=1)
    ev.add_argument(
        "--box-noise",
        type=float,
        default=0.0,
        help="edge error added to each detector box, a fraction of its size (a looser detector)",
    )
    ev.add_argument("--out", default=None, help="folder for experiments.json and the bar chart")
    ev.add_argument("--quiet", action="store_true")
    ev.set_defaults(handler=_cmd_eval)

    det = sub.add_parser("detect", help="detect switches in images; draws boxes and writes JSON")
    det.add_argument("images", nargs="+")
    det.add_argument(
        "--weights",
        default=None,
        help="ultralytics .pt or spotlight .safetensors (default: packaged model)",
    )
    det.add_argument("--out", default="detections")
    det.add_argument("--conf", type=float, default=0.25)
    det.add_argument("--iou", type=float, default=0.7)
    det.add_argument("--imgsz", type=int, default=640)
    det.set_defaults(handler=_cmd_detect)

    ref = sub.add_parser("refine", help="refine one box onto the casing edges")
    ref.add_argument("image")
    ref.add_argument("--box", type=float, nargs=4, required=True, metavar=("X1", "Y1", "X2", "Y2"))
    ref.add_argument("--method", choices=["default", "paper"], default="default")
    ref.set_defaults(handler=_cmd_refine)

    tr = sub.add_parser("train", help="train or fine-tune a detector on a YOLO data.yaml")
    tr.add_argument("data", help="path of data.yaml")
    tr.add_argument("--model", default="n", help="scale (n/s/m/l/x) or a checkpoint to fine-tune")
    tr.add_argument("--epochs", type=int, default=50)
    tr.add_argument("--imgsz", type=int, default=320)
    tr.add_argument("--batch", type=int, default=16)
    tr.add_argument("--out", default="runs/train")
    tr.add_argument("--seed", type=int, default=0)
    tr.set_defaults(handler=_cmd_train)

    val = sub.add_parser("val", help="mAP50, mAP50-95, precision and recall on a dataset split")
    val.add_argument("data", help="path of data.yaml")
    val.add_argument("--weights", default=None)
    val.add_argument("--imgsz", type=int, default=640)
    val.add_argument("--split", default="val")
    val.set_defaults(handler=_cmd_val)

    ex = sub.add_parser("export", help="export a detector to ONNX")
    ex.add_argument("out", help="path of the .onnx file")
    ex.add_argument("--weights", default=None)
    ex.add_argument("--imgsz", type=int, default=640)
    ex.set_defaults(handler=_cmd_export)

    spot = sub.add_parser("spot", help="a Boston Dynamics Spot (extra 'spot')")
    spot_sub = spot.add_subparsers(dest="spot_command", required=True)
    chk = spot_sub.add_parser(
        "check",
        help="authenticate, time-sync, list cameras, capture one hand RGB-D frame, find switches",
    )
    chk.add_argument("--hostname", required=True, help="the robot's address")
    chk.add_argument("--port", type=int, default=None, help="gRPC port (default: the SDK's 443)")
    chk.add_argument("--cert", default=None, help="PEM root certificate (default: the SDK's)")
    chk.add_argument("--config", default=None, help="SpotConfig .json/.yaml")
    chk.add_argument("--out", default="spot-check", help="output folder (default: %(default)s)")
    chk.add_argument("--weights", default=None, help="detector weights (default: packaged)")
    chk.add_argument("--no-detect", action="store_true", help="skip detection and pose")
    chk.add_argument(
        "--move", action="store_true", help="take the lease, stand, stow the arm, power off"
    )
    chk.set_defaults(handler=_cmd_spot_check)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``spotlight`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    _init_logging(args.verbose)
    handler: Handler = args.handler
    try:
        return handler(args)
    except (SpotlightError, FileNotFoundError) as exc:
        print(f"spotlight {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"spotlight {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
