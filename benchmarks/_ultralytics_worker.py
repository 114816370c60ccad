"""The side-by-side ultralytics baseline of ``benchmarks/detect.py``, run in a throwaway venv.

**Not part of spotlight**: this file is only ever run by ``benchmarks/detect.py --ultralytics-python``
as a subprocess with the interpreter of a separate virtual environment that holds ultralytics
(``scripts/make_ultralytics_env.sh``); the library, its tests and its environment never import it.

It loads one model (a checkpoint, or an architecture yaml with seeded random weights), builds the
predictor with one untimed call, then answers commands on stdin, one per line, each with one JSON
line on stdout:

* ``predict`` — time one ``YOLO.predict(bgr, imgsz, conf, device="cpu")`` call (letterbox, to
  tensor, fused channels-last forward, NMS, box scaling, Results), as ``yolo-cpu-anchor.md`` does;
* ``quit``.

Between commands the process blocks on stdin, so it never runs at the same time as the caller's
timings: the caller interleaves rounds (one of ours, one of theirs) and a load burst hits both.
As in the anchor, torchvision (whose PyPI build does not import with this torch) is replaced by a
stub whose ``ops.nms`` is ultralytics' own pure-torch ``TorchNMS.nms``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import types
from pathlib import Path


def _stub_torchvision() -> None:
    from ultralytics.utils.nms import TorchNMS

    tv = types.ModuleType("torchvision")
    ops = types.ModuleType("torchvision.ops")
    ops.nms = TorchNMS.nms  # type: ignore[attr-defined]
    tv.ops = ops  # type: ignore[attr-defined]
    tv.__version__ = "0.0-stub"  # type: ignore[attr-defined]
    sys.modules["torchvision"] = tv
    sys.modules["torchvision.ops"] = ops


def _model_source(args: argparse.Namespace, tmp: Path) -> str:
    if args.checkpoint:
        return str(args.checkpoint)
    import yaml
    from ultralytics.utils import ROOT

    cfg = yaml.safe_load((ROOT / "cfg" / "models" / "v8" / "yolov8.yaml").read_text())
    cfg["nc"] = args.nc
    out = tmp / f"yolov8{args.scale}.yaml"  # the file name selects the scale
    out.write_text(yaml.safe_dump(cfg))
    return str(out)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--checkpoint", type=Path)
    parser.add_argument("--scale", default="n")
    parser.add_argument("--nc", type=int, default=1)
    parser.add_argument("--image", type=Path, required=True, help="(S, S, 3) uint8 RGB .npy")
    parser.add_argument("--imgsz", type=int, required=True)
    parser.add_argument("--conf", type=float, default=0.25)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--tmp", type=Path, required=True)
    args = parser.parse_args()

    import numpy as np
    import torch

    _stub_torchvision()
    from ultralytics import YOLO

    torch.manual_seed(0)
    rgb = np.load(args.image)
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    yolo = YOLO(_model_source(args, args.tmp), task="detect")

    def predict() -> None:
        torch.set_num_threads(args.threads)
        yolo.predict(source=bgr, imgsz=args.imgsz, conf=args.conf, device="cpu", verbose=False)

    predict()  # builds the predictor (AutoBackend: fused, channels-last)
    commands = {"predict": predict}
    print(json.dumps({"ready": True, "ultralytics": __import__("ultralytics").__version__,
                      "torch": torch.__version__}), flush=True)  # fmt: skip
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "quit":
            break
        t0 = time.perf_counter()
        commands[cmd]()
        ms = (time.perf_counter() - t0) * 1e3
        print(json.dumps({"ms": ms, "threads": torch.get_num_threads()}), flush=True)


if __name__ == "__main__":
    main()
