"""ONNX export and an onnxruntime backend (extra ``onnx``) with the same ``detect`` API."""

from __future__ import annotations

import ast
import copy
import json
import logging
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from spotlight._deps import require
from spotlight._typing import ImageU8
from spotlight.detect._base import DetectorBase
from spotlight.detect._fast import as_plain_conv, split_c2f
from spotlight.detect._model import Detect, YoloV8, make_anchors
from spotlight.errors import CheckpointError, CheckpointFailure, InvalidInputError

__all__ = ["OnnxDetector", "export_onnx"]

logger = logging.getLogger(__name__)

_META_NAMES = "names"
_META_STRIDE = "stride"
_META_FORMAT = "spotlight_format"


class _ExportDetect(nn.Module):
    """``Detect`` (eval mode) written for onnxruntime; the same outputs up to float rounding.

    Box and class maps are concatenated separately (no ``Split`` of a joint tensor), and the DFL
    expectation is ``sum(softmax(logits) * bins)`` over the middle axis of a ``(B, 4, reg_max, A)``
    view. ``Detect``'s form (transpose, softmax over axis 1, a 1x1 convolution) is what ultralytics
    exports too, but onnxruntime's ``Softmax`` over a non-last axis transposes internally: that
    node alone took ~8 % of the YOLOv8n forward, the form here ~1.5 %.
    """

    stride: Tensor
    bins: Tensor

    def __init__(self, head: Detect, *, dynamic: bool) -> None:
        super().__init__()
        self.cv2, self.cv3 = head.cv2, head.cv3
        self.nl, self.nc, self.reg_max = head.nl, head.nc, head.reg_max
        self.dynamic = dynamic
        self.register_buffer("stride", head.stride.clone(), persistent=False)
        dfl_conv = getattr(head.dfl, "conv", None)
        bins = (
            dfl_conv.weight.detach().reshape(-1)
            if isinstance(dfl_conv, nn.Conv2d)
            else torch.arange(self.reg_max, dtype=torch.float32)
        )
        self.register_buffer("bins", bins.float().view(1, 1, -1, 1).clone(), persistent=False)
        for k in ("i", "f", "type"):
            setattr(self, k, getattr(head, k))

    def forward(self, x: list[Tensor]) -> Tensor:
        """Per-level features → ``(B, 4 + nc, A)`` (``Detect``'s eval output)."""
        b = x[0].shape[0]
        box = torch.cat([self.cv2[i](x[i]).flatten(2) for i in range(self.nl)], 2)
        cls = torch.cat([self.cv3[i](x[i]).flatten(2) for i in range(self.nl)], 2)
        shapes = [
            (f.shape[2], f.shape[3]) if self.dynamic else (int(f.shape[2]), int(f.shape[3]))
            for f in x
        ]
        anchors, strides = make_anchors(
            shapes, self.stride.tolist(), dtype=box.dtype, device=box.device
        )
        if self.reg_max > 1:
            logits = box.view(b, 4, self.reg_max, -1)
            e = (logits - logits.amax(2, keepdim=True)).exp()
            dist = (e * self.bins).sum(2) / e.sum(2)
        else:
            dist = box
        lt, rb = dist.chunk(2, 1)
        a = anchors.transpose(0, 1).unsqueeze(0)
        x1y1 = a - lt
        x2y2 = a + rb
        dbox = torch.cat(((x1y1 + x2y2) / 2, x2y2 - x1y1), 1) * strides.transpose(0, 1)
        return torch.cat((dbox, cls.sigmoid()), 1)


def export_graph_model(model: YoloV8, *, dynamic: bool) -> YoloV8:
    """A fused, contiguous-format copy of ``model`` rewritten for onnxruntime (same outputs).

    Two rewrites besides :class:`_ExportDetect`: each ``C2f``'s ``cv1`` becomes two convolutions (one
    per half) instead of a convolution and a ``Split``. onnxruntime runs convolutions in a blocked
    channel layout (NCHWc) and has to convert back to NCHW around a ``Split``, the ``Concat`` it
    feeds and the residual ``Add``: 44 layout conversions in YOLOv8n, 8 with the halves.
    """
    m = copy.deepcopy(model).float().cpu().eval()
    m.set_channels_last(False)
    if not m.fused:
        m.fuse()
    split_c2f(m, as_plain_conv)
    head = m.model[-1]
    assert isinstance(head, Detect)
    m.model[-1] = _ExportDetect(head, dynamic=dynamic)
    return m


def export_onnx(
    model: YoloV8,
    names: list[str],
    path: str | Path,
    *,
    imgsz: tuple[int, int] = (640, 640),
    dynamic: bool = True,
    opset: int = 17,
) -> Path:
    """Export ``model`` (eval mode, a fused copy) to ONNX with names/stride in its metadata.

    Args:
        model: The network.
        names: Class names stored in the metadata (``names`` as JSON).
        path: Output path.
        imgsz: ``(h, w)`` of the example input (the fixed input size when not ``dynamic``).
        dynamic: Dynamic batch/height/width axes.
        opset: ONNX opset version.

    Returns:
        The written path.
    """
    onnx = require("onnx", extra="onnx")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    m = export_graph_model(model, dynamic=dynamic)
    x = torch.zeros(1, 3, *imgsz)
    axes = (
        {"images": {0: "batch", 2: "height", 3: "width"}, "output0": {0: "batch", 2: "anchors"}}
        if dynamic
        else None
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation/tracer notes
        torch.onnx.export(
            m,
            (x,),
            str(p),
            input_names=["images"],
            output_names=["output0"],
            opset_version=opset,
            dynamic_axes=axes,
            do_constant_folding=True,
            dynamo=False,
        )
    proto = onnx.load(str(p))
    meta = {
        _META_FORMAT: "spotlight-yolov8-onnx/1",
        _META_NAMES: json.dumps(list(names)),
        _META_STRIDE: json.dumps(m.stride.tolist()),
        "imgsz": json.dumps(list(imgsz)),
        "dynamic": json.dumps(bool(dynamic)),
        "model": json.dumps(m.config.to_dict()),
    }
    for k, v in meta.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(proto, str(p))
    return p


class OnnxDetector(DetectorBase):
    """The same ``detect`` / ``detect_batch`` API, running the network on onnxruntime (CPU).

    Args:
        path: An ``.onnx`` file written by ``YoloDetector.export_onnx`` (or any YOLOv8 ONNX with
            input ``(B, 3, H, W)`` and output ``(B, 4 + nc, N)``; then pass ``names``).
        names: Class names; default from the file's metadata.
        threads: ``intra_op_num_threads`` (``None``: onnxruntime's default).
        providers: onnxruntime execution providers (default CPU).

    Raises:
        CheckpointError: If the file cannot be loaded by onnxruntime or its shapes are not YOLOv8's.
    """

    def __init__(
        self,
        path: str | Path,
        names: list[str] | None = None,
        *,
        threads: int | None = None,
        providers: list[str] | None = None,
    ) -> None:
        ort = require("onnxruntime", extra="onnx")
        p = Path(path)
        if not p.is_file():
            raise CheckpointError(f"ONNX model not found: {p}", failure=CheckpointFailure.NOT_FOUND)
        opts = ort.SessionOptions()
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        if threads is not None:
            if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
                raise InvalidInputError(
                    f"threads: expected a positive int, got {threads!r}", argument="threads"
                )
            opts.intra_op_num_threads = threads
            opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(
                str(p), sess_options=opts, providers=providers or ["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own untyped errors
            raise CheckpointError(
                f"{p}: onnxruntime cannot load it ({exc})", failure=CheckpointFailure.FORMAT
            ) from exc
        meta: dict[str, str] = dict(self.session.get_modelmeta().custom_metadata_map)
        inp = self.session.get_inputs()[0]
        out = self.session.get_outputs()[0]
        self._input_name = inp.name
        shape = list(inp.shape)
        if len(shape) != 4:
            raise CheckpointError(
                f"{p}: input has shape {shape}, expected (B, 3, H, W)",
                failure=CheckpointFailure.UNSUPPORTED,
            )
        self._fixed: tuple[int, int] | None = (
            (int(shape[2]), int(shape[3]))
            if isinstance(shape[2], int) and isinstance(shape[3], int)
            else None
        )
        try:  # ours is JSON; an ultralytics export stores Python literals ("32", "{0: 'a'}")
            stride_any = ast.literal_eval(meta.get(_META_STRIDE, "[8, 16, 32]"))
            stride = [stride_any] if isinstance(stride_any, (int, float)) else list(stride_any)
            names_any = ast.literal_eval(meta[_META_NAMES]) if _META_NAMES in meta else None
            meta_names = (
                [names_any[k] for k in sorted(names_any)]
                if isinstance(names_any, dict)
                else names_any
            )
        except (ValueError, SyntaxError, TypeError) as exc:
            raise CheckpointError(
                f"{p}: unreadable names/stride metadata in the ONNX file",
                failure=CheckpointFailure.METADATA,
            ) from exc
        out_rows = out.shape[1] if len(out.shape) == 3 else None
        if names is None:
            if meta_names is None:
                if not isinstance(out_rows, int):
                    raise CheckpointError(
                        f"{p}: no class names in the metadata; pass names=",
                        failure=CheckpointFailure.METADATA,
                    )
                meta_names = [f"class{k}" for k in range(out_rows - 4)]
            names = [str(n) for n in meta_names]
        if isinstance(out_rows, int) and out_rows != 4 + len(names):
            raise CheckpointError(
                f"{p}: output has {out_rows} rows, expected 4 + {len(names)}",
                failure=CheckpointFailure.MISMATCH,
            )
        self._names = list(names)
        self._stride = int(max(stride))
        self.path = p

    def __repr__(self) -> str:
        return f"OnnxDetector({self.path.name}, nc={self.nc}, fixed_input={self._fixed})"

    def _fixed_input(self) -> tuple[int, int] | None:
        return self._fixed

    def forward_raw(self, x: Tensor | np.ndarray[Any, Any]) -> Tensor:
        """(B, 3, H, W) float in [0, 1] → (B, 4 + nc, N), like ``YoloDetector.forward_raw``."""
        arr = x.detach().cpu().numpy() if isinstance(x, Tensor) else np.asarray(x)
        if arr.ndim != 4 or arr.shape[1] != 3 or not np.issubdtype(arr.dtype, np.floating):
            raise InvalidInputError(
                f"x: expected a float (B, 3, H, W) batch, got {arr.shape} {arr.dtype}", argument="x"
            )
        if self._fixed is not None and tuple(arr.shape[2:]) != self._fixed:
            raise InvalidInputError(
                f"x: this ONNX model takes {self._fixed[0]}x{self._fixed[1]} inputs, got "
                f"{arr.shape[2]}x{arr.shape[3]}",
                argument="x",
            )
        return self._run(np.ascontiguousarray(arr, dtype=np.float32))

    def _run(self, arr: np.ndarray[Any, Any]) -> Tensor:
        (out,) = self.session.run(None, {self._input_name: arr})
        return torch.from_numpy(np.asarray(out))

    def _prepare(self, images: list[ImageU8]) -> Tensor:
        # contiguous NCHW float32 built in one numpy pass: onnxruntime takes it without a copy
        # (the torch path's channels-last view would need one), and no torch thread pool wakes up
        # to compete with onnxruntime's for the 2 cores
        batch = np.stack(images) if len(images) > 1 else images[0][None]
        arr = np.ascontiguousarray(batch.transpose(0, 3, 1, 2), dtype=np.float32)
        np.divide(arr, np.float32(255.0), out=arr)
        return torch.from_numpy(arr)

    def _infer(self, x: Tensor) -> Tensor:
        return self._run(np.ascontiguousarray(x.numpy(), dtype=np.float32))
