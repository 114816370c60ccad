"""The fast CPU inference path of a fused :class:`~spotlight.detect.YoloV8` (``YoloDetector``'s default).

An inference-only copy of the fused network with two rewrites, both exact up to float rounding
(~1e-4 px on the raw boxes):

1. every ``Conv`` (conv + SiLU) is one oneDNN call with SiLU as a post-op and the weight pre-packed
   in oneDNN's blocked layout (``torch.ops.mkldnn._convolution_pointwise``, the kernel
   ``torch.compile``'s CPU backend emits): no separate activation pass over the output, no weight
   reorder per call; the head's plain 1x1 convolutions use the same kernel without post-op;
2. each ``C2f``'s ``cv1`` becomes two convolutions, one per output half, so that the bottlenecks
   read contiguous channels-last tensors instead of strided ``chunk`` views (which every
   convolution would first copy);
3. the head works anchor-major in the channels-last layout (:class:`_FastDetect`): no layout copies
   of the box/class maps and a last-axis DFL softmax.

:class:`FastRunner` runs that copy and, once an input shape has been seen ``trace_after`` times,
traces it for that shape and freezes it (``torch.jit.trace`` + ``torch.jit.freeze``), which removes
the Python dispatch of ~200 module calls per forward, with every weight packed for the input shape
its convolution sees (oneDNN then picks the kernel for that shape, as ``torch.compile`` does).
Frozen graphs are cached per input shape (least recently used dropped past ``cache_size``). A
trace that fails, or whose output differs from the eager copy's, is logged once and that shape
stays eager; a copy that cannot be built (no oneDNN, an unknown layer) makes
:func:`build_fast_model` return ``None`` and the caller uses the plain model.
"""

from __future__ import annotations

import copy
import functools
import logging
import warnings
from collections import OrderedDict
from typing import Any

import torch
from torch import Tensor, nn

from spotlight.detect._model import C2f, Conv, Detect, YoloV8, make_anchors, run_layers

__all__ = [
    "FastRunner",
    "as_plain_conv",
    "build_fast_model",
    "fast_path_available",
    "model_fingerprint",
    "split_c2f",
]

logger = logging.getLogger(__name__)

#: Largest raw-output difference (pixels / score) between a frozen trace and the eager copy.
_TRACE_TOLERANCE = 1e-2


@functools.cache
def _scripted_conv() -> Any:
    """``_convolution_pointwise`` as a TorchScript function.

    The tracer cannot record the op's empty ``Scalar?[]`` argument; a call of a scripted function is
    recorded (and inlined by ``freeze``) instead.
    """
    cu = torch.jit.CompilationUnit(
        """
def conv_pointwise(x: Tensor, w: Tensor, b: Optional[Tensor], padding: List[int],
                   stride: List[int], dilation: List[int], groups: int, attr: str) -> Tensor:
    scalars = torch.jit.annotate(List[Optional[number]], [])
    return torch.ops.mkldnn._convolution_pointwise(
        x, w, b, padding, stride, dilation, groups, attr, scalars, "")
"""
    )
    return cu.conv_pointwise


class _ConvAct(nn.Module):
    """``conv`` (+ SiLU when ``act``) as one oneDNN call with a pre-packed weight.

    ``weight`` is packed for no particular input size; :meth:`packed_for` packs it for one input
    shape, which lets oneDNN pick its kernel for that shape (what :class:`FastRunner` freezes:
    1.2-1.3x faster for YOLOv8s/l than the generic packing, which there is slower than aten's own
    convolution).
    """

    weight: Tensor
    dense: Tensor
    bias: Tensor | None

    def __init__(self, conv: nn.Conv2d, act: bool) -> None:
        super().__init__()
        self.padding = [int(p) for p in conv.padding]
        self.stride = [int(s) for s in conv.stride]
        self.dilation = [int(d) for d in conv.dilation]
        self.groups = int(conv.groups)
        self.attr = "swish" if act else "none"
        w = conv.weight.detach().float().contiguous()
        self.register_buffer("dense", w, persistent=False)
        self.register_buffer("weight", self.packed_for(None))
        bias = None if conv.bias is None else conv.bias.detach().float().clone()
        self.register_buffer("bias", bias)

    def packed_for(self, input_shape: list[int] | None) -> Tensor:
        """The weight in oneDNN's layout for inputs of ``input_shape`` (B, c1, H, W), or any."""
        packed: Tensor = torch.ops.mkldnn._reorder_convolution_weight(
            self.dense, self.padding, self.stride, self.dilation, self.groups, input_shape
        )
        return packed

    def forward(self, x: Tensor) -> Tensor:
        """(B, c1, H, W) float32 → (B, c2, H / s, W / s)."""
        if torch.jit.is_tracing():  # type: ignore[attr-defined,no-untyped-call]
            out: Tensor = _scripted_conv()(
                x, self.weight, self.bias, self.padding, self.stride, self.dilation,
                self.groups, self.attr,
            )  # fmt: skip
            return out
        y: Tensor = torch.ops.mkldnn._convolution_pointwise(
            x, self.weight, self.bias, self.padding, self.stride, self.dilation, self.groups,
            self.attr, [], "",
        )  # fmt: skip
        return y


def _half(conv: nn.Conv2d, rows: slice) -> nn.Conv2d:
    """The 1x1 ``conv`` restricted to output channels ``rows`` (weights copied)."""
    w = conv.weight.detach()[rows]
    out = nn.Conv2d(conv.in_channels, int(w.shape[0]), 1, bias=conv.bias is not None)
    out.requires_grad_(False)
    with torch.no_grad():
        out.weight.copy_(w)
        if conv.bias is not None and out.bias is not None:
            out.bias.copy_(conv.bias.detach()[rows])
    return out


class _SplitC2f(nn.Module):
    """``C2f`` whose ``cv1`` is two convolutions (one per half): contiguous bottleneck inputs."""

    def __init__(self, c2f: C2f, make: Any) -> None:
        super().__init__()
        conv = c2f.cv1.conv
        if not isinstance(conv, nn.Conv2d) or conv.kernel_size != (1, 1) or conv.groups != 1:
            raise TypeError("C2f.cv1 is not a 1x1 convolution")
        c = c2f.c
        self.cv1a = make(_half(conv, slice(0, c)), c2f.cv1.act)
        self.cv1b = make(_half(conv, slice(c, 2 * c)), c2f.cv1.act)
        self.m = c2f.m
        self.cv2 = c2f.cv2

    def forward(self, x: Tensor) -> Tensor:
        """(B, c1, H, W) → (B, c2, H, W), as ``C2f.forward``."""
        y = [self.cv1a(x), self.cv1b(x)]
        for m in self.m:
            y.append(m(y[-1]))
        out: Tensor = self.cv2(torch.cat(y, 1))
        return out


class _FastDetect(nn.Module):
    """``Detect`` (eval mode) computed anchor-major, in the channels-last layout of its inputs.

    A channels-last ``(B, C, h, w)`` map is a contiguous ``(B, h·w, C)`` array, so the box and class
    maps are concatenated over levels without any layout copy, the DFL softmax runs over the last
    axis (16 contiguous bins) and its expectation is a matrix-vector product; only the small final
    ``(B, A, 4 + nc)`` result is transposed to ``Detect``'s ``(B, 4 + nc, A)``.
    """

    bins: Tensor

    def __init__(self, head: Detect) -> None:
        super().__init__()
        self.cv2, self.cv3 = head.cv2, head.cv3
        self.nl, self.nc, self.reg_max = head.nl, head.nc, head.reg_max
        self.strides = [float(v) for v in head.stride.tolist()]
        dfl_conv = getattr(head.dfl, "conv", None)
        bins = (
            dfl_conv.weight.detach().reshape(-1)
            if isinstance(dfl_conv, nn.Conv2d)
            else torch.arange(self.reg_max, dtype=torch.float32)
        )
        self.register_buffer("bins", bins.float().clone(), persistent=False)
        self._anchor_key: tuple[Any, ...] | None = None
        self._anchors = torch.empty(0)
        self._stride_col = torch.empty(0)
        _copy_tags(head, self)

    def _anchors_for(self, shapes: list[tuple[int, int]], ref: Tensor) -> tuple[Tensor, Tensor]:
        key = (tuple(shapes), ref.dtype, ref.device)
        if key != self._anchor_key:
            self._anchors, self._stride_col = make_anchors(
                shapes, self.strides, dtype=ref.dtype, device=ref.device
            )
            self._anchor_key = key
        return self._anchors, self._stride_col

    def forward(self, x: list[Tensor]) -> Tensor:
        """Per-level features → ``(B, 4 + nc, A)``, as ``Detect`` in eval mode."""
        b = int(x[0].shape[0])
        boxes, scores, shapes = [], [], []
        for i in range(self.nl):
            box_map, cls_map = self.cv2[i](x[i]), self.cv3[i](x[i])
            shapes.append((int(box_map.shape[2]), int(box_map.shape[3])))
            boxes.append(box_map.permute(0, 2, 3, 1).reshape(b, -1, 4 * self.reg_max))
            scores.append(cls_map.permute(0, 2, 3, 1).reshape(b, -1, self.nc))
        box, cls = torch.cat(boxes, 1), torch.cat(scores, 1)  # (B, A, 64), (B, A, nc)
        anchors, strides = self._anchors_for(shapes, box)  # (A, 2), (A, 1)
        if self.reg_max > 1:
            a = box.shape[1]
            dist = torch.matmul(box.view(b, a, 4, self.reg_max).softmax(-1), self.bins)
        else:
            dist = box
        lt, rb = dist[..., :2], dist[..., 2:]
        x1y1 = anchors - lt
        x2y2 = anchors + rb
        dbox = torch.cat(((x1y1 + x2y2) / 2, x2y2 - x1y1), -1) * strides
        return torch.cat((dbox, cls.sigmoid()), -1).transpose(1, 2).contiguous()


class _FastNet(nn.Module):
    """The layers of a rewritten :class:`YoloV8`, run as ``YoloV8.forward`` does (eval mode)."""

    def __init__(self, model: YoloV8) -> None:
        super().__init__()
        self.model = model.model
        self.save = set(model.save)

    def forward(self, x: Tensor) -> Tensor:
        """(B, 3, H, W) → (B, 4 + nc, N)."""
        result: Tensor = run_layers(self.model, self.save, x)
        return result


def _copy_tags(src: nn.Module, dst: nn.Module) -> None:
    for k in ("i", "f", "type"):
        if hasattr(src, k):
            setattr(dst, k, getattr(src, k))


def split_c2f(model: YoloV8, make: Any) -> YoloV8:
    """Replace (in place) every top-level ``C2f`` of ``model`` by :class:`_SplitC2f`.

    Args:
        model: A fused network (its ``cv1`` convolutions have a bias).
        make: ``make(conv, act) -> nn.Module`` builds each half (a ``Conv``-like module).
    """
    for i, layer in enumerate(model.model):
        if isinstance(layer, C2f):
            new = _SplitC2f(layer, make)
            _copy_tags(layer, new)
            model.model[i] = new
    return model


def as_plain_conv(conv: nn.Conv2d, act: bool) -> Conv:
    """A fused ``Conv`` (bias, no BatchNorm) around ``conv``: what ONNX export of a half uses."""
    out = Conv(conv.in_channels, conv.out_channels, 1, act=act)
    out.conv = conv
    out.bn = nn.Identity()
    return out


def _replace_convs(module: nn.Module) -> None:
    for name, child in list(module.named_children()):
        if isinstance(child, Conv):
            if not isinstance(child.bn, nn.Identity):
                raise TypeError("the model is not fused")
            new = _ConvAct(child.conv, child.act)
            _copy_tags(child, new)
            setattr(module, name, new)
        elif isinstance(child, nn.Conv2d) and isinstance(module, nn.Sequential):
            setattr(module, name, _ConvAct(child, False))  # the head's last 1x1 convolutions
        elif not isinstance(child, _ConvAct):
            _replace_convs(child)


def _probe() -> bool:
    """Whether oneDNN's fused conv + SiLU works here and agrees with the reference ops."""
    if not torch.backends.mkldnn.is_available():  # type: ignore[no-untyped-call]
        return False
    try:
        gen = torch.Generator().manual_seed(0)
        conv = nn.Conv2d(8, 16, 3, padding=1)
        with torch.no_grad():
            conv.weight.copy_(torch.randn(conv.weight.shape, generator=gen))
        x = torch.randn(1, 8, 9, 7, generator=gen).contiguous(memory_format=torch.channels_last)
        with torch.inference_mode():
            got = _ConvAct(conv, True)(x)
            ref = nn.functional.silu(conv(x))
        return bool(torch.allclose(got, ref, atol=1e-4, rtol=1e-4))
    except Exception as exc:  # noqa: BLE001  # any failure of the optional kernel: not available
        logger.debug("oneDNN fused convolution unavailable: %s", exc)
        return False


@functools.cache
def fast_path_available() -> bool:
    """Whether :func:`build_fast_model` can work in this torch build (checked once)."""
    return _probe()


def build_fast_model(model: YoloV8) -> nn.Module | None:
    """An inference-only fast copy of a fused, eval-mode CPU float32 ``model``, or ``None``.

    The copy shares no storage with ``model``: changing ``model``'s weights later does not reach it
    (see :func:`model_fingerprint`).
    """
    if not (model.fused and not model.training and fast_path_available()):
        return None
    p = next(model.parameters(), None)
    if p is None or p.device.type != "cpu" or p.dtype != torch.float32:
        return None
    try:
        with torch.no_grad():
            fast = copy.deepcopy(model).eval()
            fast.requires_grad_(False)
            split_c2f(fast, as_plain_conv)
            head = fast.model[-1]
            if not isinstance(head, Detect):
                return None
            fast.model[-1] = _FastDetect(head)
            _replace_convs(fast)
            net = _FastNet(fast).eval()
    except Exception as exc:  # noqa: BLE001  # an unexpected layer: use the plain model
        logger.info("fast inference path not used: %s", exc)
        return None
    return net


def model_fingerprint(model: nn.Module) -> tuple[Any, ...]:
    """Identity + version of every parameter and buffer: changes when any is replaced or edited."""
    tensors = [*model.parameters(), *model.buffers()]
    return (model.training, *((id(t), t.data_ptr(), t._version) for t in tensors))


def _run_recording_conv_inputs(
    net: nn.Module, x: Tensor
) -> tuple[Tensor, dict[_ConvAct, list[int]]]:
    """``net(x)``, and the input shape every :class:`_ConvAct` of ``net`` saw."""
    shapes: dict[_ConvAct, list[int]] = {}

    def record(m: nn.Module, args: tuple[Tensor, ...]) -> None:
        if isinstance(m, _ConvAct):
            shapes[m] = list(args[0].shape)

    hooks = [m.register_forward_pre_hook(record) for m in net.modules() if isinstance(m, _ConvAct)]
    try:
        out = net(x)
    finally:
        for h in hooks:
            h.remove()
    assert isinstance(out, Tensor)
    return out, shapes


class FastRunner:
    """Runs a :func:`build_fast_model` copy, eager or traced + frozen per input shape.

    Args:
        fast: The fast copy.
        channels_last: Feed channels-last inputs (a copy only when the input is not already).
        trace: Trace + freeze shapes seen at least ``trace_after`` times.
        trace_after: Calls of a shape before it is traced.
        cache_size: Frozen graphs kept (least recently used dropped).
    """

    def __init__(
        self,
        fast: nn.Module,
        *,
        channels_last: bool = True,
        trace: bool = True,
        trace_after: int = 2,
        cache_size: int = 8,
    ) -> None:
        self.fast = fast
        self.channels_last = channels_last
        self.trace = trace
        self.trace_after = max(int(trace_after), 1)
        self.cache_size = max(int(cache_size), 1)
        self._seen: dict[tuple[int, ...], int] = {}
        self._frozen: OrderedDict[tuple[int, ...], Any] = OrderedDict()
        self._no_trace: set[tuple[int, ...]] = set()

    def __call__(self, x: Tensor) -> Tensor:
        """(B, 3, H, W) float32 CPU input → (B, 4 + nc, N), under ``torch.inference_mode``."""
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        key = tuple(int(s) for s in x.shape)
        with torch.inference_mode():
            frozen = self._frozen.get(key)
            if frozen is not None:
                self._frozen.move_to_end(key)
                try:
                    out: Tensor = frozen(x)
                    return out
                except Exception as exc:  # noqa: BLE001  # fails at run time: stay eager
                    logger.warning("frozen detector graph failed for %s (%s); eager", key, exc)
                    del self._frozen[key]
                    self._no_trace.add(key)
            elif self.trace and key not in self._no_trace:
                n = self._seen.get(key, 0) + 1
                self._seen[key] = n
                if n >= self.trace_after:
                    return self._trace(key, x)
            res = self.fast(x)
            assert isinstance(res, Tensor)
            return res

    def _trace(self, key: tuple[int, ...], x: Tensor) -> Tensor:
        eager, shapes = _run_recording_conv_inputs(self.fast, x)
        generic = {m: m.weight for m in shapes}
        try:
            for m, shape in shapes.items():  # frozen as constants: the eager copy keeps `generic`
                m.weight = m.packed_for(shape)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # TracerWarnings about shape-dependent code
                traced = torch.jit.trace(self.fast, x, check_trace=False)  # type: ignore[no-untyped-call]
                frozen = torch.jit.freeze(traced.eval())
                got = frozen(x)
            diff = float((got - eager).abs().max())
            if not diff <= _TRACE_TOLERANCE:
                raise RuntimeError(f"frozen output differs from eager by {diff:.3g}")
        except Exception as exc:  # noqa: BLE001  # an optimisation: never fail the call
            logger.warning("detector: not tracing input shape %s (%s); staying eager", key, exc)
            self._no_trace.add(key)
            return eager
        finally:
            for m, w in generic.items():
                m.weight = w
        self._frozen[key] = frozen
        while len(self._frozen) > self.cache_size:
            self._frozen.popitem(last=False)
        self._seen.pop(key, None)
        return eager
