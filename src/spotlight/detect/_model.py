"""The YOLOv8 detection network in plain PyTorch, written from the published architecture.

Module and parameter names follow ultralytics' ``DetectionModel`` one to one, so an ultralytics
``state_dict`` loads with **the identity mapping**: layer ``i`` of the yaml is ``model.{i}``, and inside
it the names are ultralytics' own (``conv``/``bn`` of a ``Conv``, ``cv1``/``cv2``/``m.{k}`` of a ``C2f``,
``cv2.{level}.{j}`` / ``cv3.{level}.{j}`` / ``dfl.conv`` of the ``Detect`` head).

In training mode the model returns the list of raw per-level head maps, each
``(B, 4 * reg_max + nc, H / s, W / s)`` for the strides in ``model.stride`` (8, 16, 32). In eval mode it
returns the decoded ``(B, 4 + nc, N)`` tensor: rows 0-3 are ``cx, cy, w, h`` in input pixels, rows
``4:`` the per-class sigmoid scores; ``N`` runs over stride 8, 16, 32 levels, row-major inside a level.
"""

from __future__ import annotations

import ast
import copy
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn
from torch.nn import functional

from spotlight.detect._limits import DEFAULT_LIMITS, RAW_ERRORS, LoadLimits, limit_error
from spotlight.errors import CheckpointError, CheckpointFailure, InvalidInputError

__all__ = [
    "DFL",
    "SCALES",
    "SPPF",
    "YOLOV8_BACKBONE",
    "YOLOV8_HEAD",
    "Bottleneck",
    "C2f",
    "Concat",
    "Conv",
    "Detect",
    "ModelConfig",
    "Upsample",
    "YoloV8",
    "build_model",
    "check_model_config",
    "fuse_conv_and_bn",
    "make_divisible",
    "planned_state_dict",
    "run_layers",
    "standard_config_for",
]

#: ``scale -> (depth_multiple, width_multiple, max_channels)``, as in ultralytics' ``yolov8.yaml``.
SCALES: dict[str, tuple[float, float, int]] = {
    "n": (0.33, 0.25, 1024),
    "s": (0.33, 0.50, 1024),
    "m": (0.67, 0.75, 768),
    "l": (1.00, 1.00, 512),
    "x": (1.00, 1.25, 512),
}

#: ``[from, repeats, module, args]`` rows of ``yolov8.yaml`` (backbone), layers 0-9.
YOLOV8_BACKBONE: list[list[Any]] = [
    [-1, 1, "Conv", [64, 3, 2]],  # 0-P1/2
    [-1, 1, "Conv", [128, 3, 2]],  # 1-P2/4
    [-1, 3, "C2f", [128, True]],
    [-1, 1, "Conv", [256, 3, 2]],  # 3-P3/8
    [-1, 6, "C2f", [256, True]],
    [-1, 1, "Conv", [512, 3, 2]],  # 5-P4/16
    [-1, 6, "C2f", [512, True]],
    [-1, 1, "Conv", [1024, 3, 2]],  # 7-P5/32
    [-1, 3, "C2f", [1024, True]],
    [-1, 1, "SPPF", [1024, 5]],  # 9
]

#: ``[from, repeats, module, args]`` rows of ``yolov8.yaml`` (neck + head), layers 10-22.
YOLOV8_HEAD: list[list[Any]] = [
    [-1, 1, "nn.Upsample", [None, 2, "nearest"]],
    [[-1, 6], 1, "Concat", [1]],  # cat backbone P4
    [-1, 3, "C2f", [512]],  # 12
    [-1, 1, "nn.Upsample", [None, 2, "nearest"]],
    [[-1, 4], 1, "Concat", [1]],  # cat backbone P3
    [-1, 3, "C2f", [256]],  # 15 (P3/8-small)
    [-1, 1, "Conv", [256, 3, 2]],
    [[-1, 12], 1, "Concat", [1]],  # cat head P4
    [-1, 3, "C2f", [512]],  # 18 (P4/16-medium)
    [-1, 1, "Conv", [512, 3, 2]],
    [[-1, 9], 1, "Concat", [1]],  # cat head P5
    [-1, 3, "C2f", [1024]],  # 21 (P5/32-large)
    [[15, 18, 21], 1, "Detect", ["nc"]],  # Detect(P3, P4, P5)
]

_BN_EPS = 1e-3
_BN_MOMENTUM = 0.03


def make_divisible(x: float, divisor: int = 8) -> int:
    """Smallest multiple of ``divisor`` that is >= ``x`` (ultralytics' channel rounding)."""
    return int(math.ceil(x / divisor) * divisor)


def _autopad(k: int, d: int = 1) -> int:
    """'same' padding for an odd kernel ``k`` with dilation ``d``."""
    if d > 1:
        k = d * (k - 1) + 1
    return k // 2


def fuse_conv_and_bn(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> nn.Conv2d:
    """Fold an eval-mode BatchNorm into the preceding convolution.

    Args:
        conv: The convolution (with or without bias).
        bn: The BatchNorm that follows it; its running statistics are used.

    Returns:
        A new ``Conv2d`` with bias whose output equals ``bn(conv(x))`` in eval mode.
    """
    fused = nn.Conv2d(
        conv.in_channels,
        conv.out_channels,
        kernel_size=conv.kernel_size,  # type: ignore[arg-type]
        stride=conv.stride,  # type: ignore[arg-type]
        padding=conv.padding,  # type: ignore[arg-type]
        dilation=conv.dilation,  # type: ignore[arg-type]
        groups=conv.groups,
        bias=True,
    ).to(device=conv.weight.device, dtype=conv.weight.dtype)
    fused.requires_grad_(False)
    with torch.no_grad():
        assert bn.running_var is not None
        assert bn.running_mean is not None
        scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        w = conv.weight.view(conv.out_channels, -1)
        fused.weight.copy_((torch.diag(scale) @ w).view(fused.weight.shape))
        b_conv = (
            torch.zeros(conv.out_channels, device=w.device, dtype=w.dtype)
            if conv.bias is None
            else conv.bias
        )
        b_bn = bn.bias - bn.weight * bn.running_mean / torch.sqrt(bn.running_var + bn.eps)
        assert fused.bias is not None
        fused.bias.copy_(scale * b_conv + b_bn)
    return fused


class Conv(nn.Module):
    """Conv2d (no bias) → BatchNorm2d (eps 1e-3, momentum 0.03) → SiLU; ``padding = k // 2``.

    After :meth:`fuse` the BatchNorm is folded into ``conv`` (which then has a bias) and ``bn`` is an
    ``nn.Identity``.
    """

    def __init__(
        self, c1: int, c2: int, k: int = 1, s: int = 1, g: int = 1, d: int = 1, act: bool = True
    ) -> None:
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, _autopad(k, d), groups=g, dilation=d, bias=False)
        self.bn: nn.Module = nn.BatchNorm2d(c2, eps=_BN_EPS, momentum=_BN_MOMENTUM)
        self.act = bool(act)

    def forward(self, x: Tensor) -> Tensor:
        """(B, c1, H, W) → (B, c2, H / s, W / s)."""
        y: Tensor = self.bn(self.conv(x))
        if not self.act:
            return y
        # in place when no graph is recorded (inference): one allocation less per layer
        return functional.silu(y, inplace=not (torch.is_grad_enabled() and y.requires_grad))

    def fuse(self) -> None:
        """Fold ``bn`` into ``conv`` (inference only)."""
        if isinstance(self.bn, nn.BatchNorm2d):
            self.conv = fuse_conv_and_bn(self.conv, self.bn)
            self.bn = nn.Identity()


class Bottleneck(nn.Module):
    """Two 3x3 ``Conv`` with an optional residual (used when ``shortcut`` and ``c1 == c2``)."""

    def __init__(
        self,
        c1: int,
        c2: int,
        shortcut: bool = True,
        g: int = 1,
        k: tuple[int, int] = (3, 3),
        e: float = 0.5,
    ) -> None:
        super().__init__()
        c_ = int(c2 * e)
        self.cv1 = Conv(c1, c_, k[0], 1)
        self.cv2 = Conv(c_, c2, k[1], 1, g=g)
        self.add = bool(shortcut and c1 == c2)

    def forward(self, x: Tensor) -> Tensor:
        """(B, c1, H, W) → (B, c2, H, W)."""
        y: Tensor = self.cv2(self.cv1(x))
        if not self.add:
            return y
        return y.add_(x) if not (torch.is_grad_enabled() and y.requires_grad) else x + y


class C2f(nn.Module):
    """CSP bottleneck with two convolutions, YOLOv8's main block.

    ``cv1`` splits into two halves of ``c = int(c2 * e)`` channels; each of the ``n`` bottlenecks
    takes the last chunk; ``cv2`` fuses the ``2 + n`` chunks.
    """

    def __init__(
        self, c1: int, c2: int, n: int = 1, shortcut: bool = False, g: int = 1, e: float = 0.5
    ) -> None:
        super().__init__()
        self.c = int(c2 * e)
        self.cv1 = Conv(c1, 2 * self.c, 1, 1)
        self.cv2 = Conv((2 + n) * self.c, c2, 1)
        self.m = nn.ModuleList(
            Bottleneck(self.c, self.c, shortcut, g, k=(3, 3), e=1.0) for _ in range(n)
        )

    def forward(self, x: Tensor) -> Tensor:
        """(B, c1, H, W) → (B, c2, H, W)."""
        y = list(self.cv1(x).chunk(2, 1))
        for m in self.m:
            y.append(m(y[-1]))
        out: Tensor = self.cv2(torch.cat(y, 1))
        return out


class SPPF(nn.Module):
    """Spatial pyramid pooling, fast: three chained ``k``x``k`` max-pools, concatenated."""

    def __init__(self, c1: int, c2: int, k: int = 5) -> None:
        super().__init__()
        c_ = c1 // 2
        self.cv1 = Conv(c1, c_, 1, 1)
        self.cv2 = Conv(c_ * 4, c2, 1, 1)
        self.m = nn.MaxPool2d(kernel_size=k, stride=1, padding=k // 2)

    def forward(self, x: Tensor) -> Tensor:
        """(B, c1, H, W) → (B, c2, H, W)."""
        y = [self.cv1(x)]
        for _ in range(3):
            y.append(self.m(y[-1]))
        out: Tensor = self.cv2(torch.cat(y, 1))
        return out


class Concat(nn.Module):
    """Concatenate a list of tensors along ``dimension``."""

    def __init__(self, dimension: int = 1) -> None:
        super().__init__()
        self.d = dimension

    def forward(self, x: list[Tensor]) -> Tensor:
        """Concatenation of ``x`` along ``self.d``."""
        return torch.cat(x, self.d)


class Upsample(nn.Module):
    """Nearest-neighbour upsampling by an integer ``scale_factor`` (``nn.Upsample`` equivalent)."""

    def __init__(self, scale_factor: int = 2) -> None:
        super().__init__()
        self.scale_factor = int(scale_factor)

    def forward(self, x: Tensor) -> Tensor:
        """(B, C, H, W) → (B, C, s·H, s·W)."""
        return functional.interpolate(x, scale_factor=float(self.scale_factor), mode="nearest")


class DFL(nn.Module):
    """Distribution focal loss integral: softmax over ``c1`` bins, expectation against ``0..c1-1``.

    The fixed 1x1 convolution ``conv`` (weight ``arange(c1)``) is kept as a (frozen) parameter because
    ultralytics' ``state_dict`` carries it.
    """

    def __init__(self, c1: int = 16) -> None:
        super().__init__()
        self.conv = nn.Conv2d(c1, 1, 1, bias=False).requires_grad_(False)
        with torch.no_grad():
            self.conv.weight.copy_(torch.arange(c1, dtype=torch.float32).view(1, c1, 1, 1))
        self.c1 = c1

    def forward(self, x: Tensor) -> Tensor:
        """(B, 4 * c1, A) logits → (B, 4, A) expected distances in grid units."""
        b, _, a = x.shape
        out: Tensor = self.conv(x.view(b, 4, self.c1, a).transpose(2, 1).softmax(1))
        return out.view(b, 4, a)


def make_anchors(
    shapes: Sequence[tuple[int, int]],
    strides: Sequence[float],
    *,
    offset: float = 0.5,
    dtype: torch.dtype = torch.float32,
    device: torch.device | None = None,
) -> tuple[Tensor, Tensor]:
    """Anchor points (grid-cell centres, grid units) and their strides for every level.

    Args:
        shapes: ``(h, w)`` of each feature map, stride order.
        strides: Stride of each level in pixels.
        offset: Cell-centre offset (0.5).
        dtype: Output dtype.
        device: Output device.

    Returns:
        ``(A, 2)`` anchor ``(x, y)`` and ``(A, 1)`` strides, levels concatenated, row-major per level.
    """
    points, stride_list = [], []
    for (h, w), s in zip(shapes, strides, strict=True):
        sx = torch.arange(w, device=device, dtype=dtype) + offset
        sy = torch.arange(h, device=device, dtype=dtype) + offset
        gy, gx = torch.meshgrid(sy, sx, indexing="ij")
        points.append(torch.stack((gx, gy), -1).view(-1, 2))
        stride_list.append(torch.full((h * w, 1), float(s), dtype=dtype, device=device))
    return torch.cat(points), torch.cat(stride_list)


class Detect(nn.Module):
    """YOLOv8's anchor-free decoupled head with DFL box regression.

    For each level: ``cv2[i]`` = Conv3x3 → Conv3x3 → Conv1x1 to ``4 * reg_max`` box logits, ``cv3[i]`` =
    Conv3x3 → Conv3x3 → Conv1x1 to ``nc`` class logits.
    """

    stride: Tensor

    def __init__(self, nc: int, ch: Sequence[int], *, reg_max: int = 16) -> None:
        super().__init__()
        self.nc = int(nc)
        self.nl = len(ch)
        self.reg_max = int(reg_max)
        self.no = self.nc + 4 * self.reg_max
        c2 = max(16, ch[0] // 4, 4 * self.reg_max)
        c3 = max(ch[0], min(self.nc, 100))
        self.cv2 = nn.ModuleList(
            nn.Sequential(Conv(x, c2, 3), Conv(c2, c2, 3), nn.Conv2d(c2, 4 * self.reg_max, 1))
            for x in ch
        )
        self.cv3 = nn.ModuleList(
            nn.Sequential(Conv(x, c3, 3), Conv(c3, c3, 3), nn.Conv2d(c3, self.nc, 1)) for x in ch
        )
        self.dfl: nn.Module = DFL(self.reg_max) if self.reg_max > 1 else nn.Identity()
        self.register_buffer("stride", torch.zeros(self.nl), persistent=False)
        self._anchor_key: tuple[Any, ...] | None = None
        self._anchors = torch.empty(0)
        self._strides = torch.empty(0)

    def _anchors_for(self, feats: Sequence[Tensor]) -> tuple[Tensor, Tensor]:
        if torch.jit.is_tracing() or torch.onnx.is_in_onnx_export():  # type: ignore[no-untyped-call,attr-defined]
            # keep the sizes symbolic so that a dynamic-shape export computes anchors in the graph
            traced = [(f.shape[2], f.shape[3]) for f in feats]
            anchors, strides = make_anchors(
                traced, self.stride.tolist(), dtype=feats[0].dtype, device=feats[0].device
            )
            return anchors.transpose(0, 1), strides.transpose(0, 1)
        shapes = [(int(f.shape[2]), int(f.shape[3])) for f in feats]
        key = (tuple(shapes), feats[0].dtype, feats[0].device, tuple(self.stride.tolist()))
        if key != self._anchor_key:
            anchors, strides = make_anchors(
                shapes, self.stride.tolist(), dtype=feats[0].dtype, device=feats[0].device
            )
            self._anchors, self._strides = anchors.transpose(0, 1), strides.transpose(0, 1)
            self._anchor_key = key
        return self._anchors, self._strides

    def forward(self, x: list[Tensor]) -> list[Tensor] | Tensor:
        """Per-level features → raw maps (training) or decoded ``(B, 4 + nc, A)`` (eval)."""
        feats = [torch.cat((self.cv2[i](x[i]), self.cv3[i](x[i])), 1) for i in range(self.nl)]
        if self.training:
            return feats
        return self.decode(feats)

    def decode(self, feats: Sequence[Tensor]) -> Tensor:
        """Decode raw per-level maps ``(B, 4 * reg_max + nc, h, w)`` into ``(B, 4 + nc, A)``.

        Rows 0-3 are ``cx, cy, w, h`` in input pixels, rows ``4:`` sigmoid class scores.
        """
        b = feats[0].shape[0]
        anchors, strides = self._anchors_for(feats)
        x_cat = torch.cat([f.reshape(b, self.no, -1) for f in feats], 2)
        box, cls = torch.split(x_cat, [4 * self.reg_max, self.nc], 1)
        dist = self.dfl(box)
        lt, rb = dist.chunk(2, 1)
        a = anchors.unsqueeze(0)
        x1y1 = a - lt
        x2y2 = a + rb
        dbox = torch.cat(((x1y1 + x2y2) / 2, x2y2 - x1y1), 1) * strides
        return torch.cat((dbox, cls.sigmoid()), 1)

    def bias_init(self) -> None:
        """Ultralytics' head bias prior (box logits 1.0, class prior 5 objects per 640² image)."""
        with torch.no_grad():
            for a, b, s in zip(self.cv2, self.cv3, self.stride.tolist(), strict=True):
                box_out, cls_out = a[-1], b[-1]  # type: ignore[index]
                box_out.bias.fill_(1.0)
                cls_out.bias[: self.nc] = math.log(5 / self.nc / (640 / s) ** 2)


@dataclass(frozen=True)
class ModelConfig:
    """What is needed to rebuild a YOLOv8 network (the library's checkpoint metadata stores it).

    Attributes:
        nc: Number of classes.
        depth: Depth multiple (repeats of each C2f are ``max(round(n * depth), 1)``).
        width: Width multiple (channels are ``make_divisible(min(c, max_channels) * width, 8)``).
        max_channels: Channel cap before the width multiple.
        scale: The standard scale letter these multiples come from, or ``None`` for custom ones.
        reg_max: DFL bins per box side.
        backbone: yaml rows of the backbone; ``None`` means YOLOv8's.
        head: yaml rows of the neck + head; ``None`` means YOLOv8's.
    """

    nc: int
    depth: float
    width: float
    max_channels: int
    scale: str | None = None
    reg_max: int = 16
    backbone: list[list[Any]] | None = None
    head: list[list[Any]] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (``backbone``/``head`` omitted when they are YOLOv8's)."""
        d: dict[str, Any] = {
            "nc": self.nc,
            "depth": self.depth,
            "width": self.width,
            "max_channels": self.max_channels,
            "scale": self.scale,
            "reg_max": self.reg_max,
        }
        if self.backbone is not None:
            d["backbone"] = self.backbone
        if self.head is not None:
            d["head"] = self.head
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ModelConfig:
        """Inverse of :meth:`to_dict`; checks every field's type (the dict comes from a file).

        Raises:
            InvalidInputError: Naming the field (``model.<field>``) that is missing or mistyped.
        """
        if not isinstance(d, Mapping):
            raise InvalidInputError(
                f"model: must be a mapping, got {type(d).__name__}", argument="model"
            )

        def field(key: str, kinds: tuple[type, ...], default: Any = ...) -> Any:
            if key not in d and default is not ...:
                return default
            if key not in d:
                raise InvalidInputError(f"model.{key}: missing", argument=f"model.{key}")
            v = d[key]
            ok = isinstance(v, kinds) and not (isinstance(v, bool) and bool not in kinds)
            if ok and isinstance(v, float) and not math.isfinite(v):
                ok = False
            if not ok:
                raise InvalidInputError(
                    f"model.{key}: expected {' or '.join(k.__name__ for k in kinds)}, got "
                    f"{type(v).__name__} {_short_repr(v)}",
                    argument=f"model.{key}",
                )
            return v

        scale = field("scale", (str, type(None)), None)
        return cls(
            nc=field("nc", (int,)),
            depth=float(field("depth", (int, float))),
            width=float(field("width", (int, float))),
            max_channels=field("max_channels", (int,)),
            scale=scale,
            reg_max=field("reg_max", (int,), 16),
            backbone=field("backbone", (list, type(None)), None),
            head=field("head", (list, type(None)), None),
        )


def _short_repr(v: Any, n: int = 40) -> str:
    try:
        text = repr(v)
    except RAW_ERRORS:
        return "?"
    return text if len(text) <= n else text[:n] + "…"


_MODULES = {"Conv", "C2f", "SPPF", "nn.Upsample", "Upsample", "Concat", "Detect"}


_MAX_LITERAL = 256  # longer strings are never parsed (the longest real argument is 9 characters)


def _literal(a: Any, nc: int) -> Any:
    if isinstance(a, str) and a == "nc":
        return nc
    if isinstance(a, str) and len(a) <= _MAX_LITERAL:
        try:
            return ast.literal_eval(a)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            return a
    return a


def _parse_layers(cfg: ModelConfig) -> tuple[list[nn.Module], list[int], list[int], list[int]]:
    """Build the layer list like ultralytics' ``parse_model``.

    Returns:
        The layers, the sorted ``save`` indices, the output channels and the stride of each layer.
    """
    rows = (cfg.backbone if cfg.backbone is not None else YOLOV8_BACKBONE) + (
        cfg.head if cfg.head is not None else YOLOV8_HEAD
    )
    ch: list[int] = []  # output channels of each layer
    strides: list[int] = []  # total stride of each layer's output
    layers: list[nn.Module] = []
    save: list[int] = []
    n_backbone = len(cfg.backbone if cfg.backbone is not None else YOLOV8_BACKBONE)
    for i, row in enumerate(rows):
        if not (isinstance(row, (list, tuple)) and len(row) == 4):
            raise InvalidInputError(f"model config: layer {i} is not [from, n, module, args]")
        f, n, name, args = row
        where = "head" if i >= n_backbone else "backbone"
        if name not in _MODULES:
            raise InvalidInputError(
                f"model config: layer {i} uses {name!r}; only the YOLOv8 modules "
                f"{sorted(_MODULES)} are supported",
                argument=where,
            )
        args = [_literal(a, cfg.nc) for a in args]
        n = max(round(int(n) * cfg.depth), 1) if int(n) > 1 else int(n)
        src = [f] if isinstance(f, int) else list(f)
        for j in src:
            if not isinstance(j, int) or not (j == -1 or 0 <= j < i or -i <= j < 0):
                raise InvalidInputError(
                    f"model config: layer {i} has a bad 'from' {f!r}", argument=where
                )
        c_in = [ch[j] if i > 0 else 3 for j in src]
        s_in = [strides[j] if i > 0 else 1 for j in src]
        m: nn.Module
        if name in {"Conv", "C2f", "SPPF"}:
            c1, c2 = c_in[0], int(args[0])
            if c2 != cfg.nc:
                c2 = make_divisible(min(c2, cfg.max_channels) * cfg.width, 8)
            if name == "Conv":
                k = int(args[1]) if len(args) > 1 else 1
                s = int(args[2]) if len(args) > 2 else 1
                if n == 1:
                    m = Conv(c1, c2, k, s)
                else:
                    m = nn.Sequential(*(Conv(c1 if r == 0 else c2, c2, k, s) for r in range(n)))
                stride = s_in[0] * s**n
            elif name == "C2f":
                m = C2f(c1, c2, n, bool(args[1]) if len(args) > 1 else False)
                stride = s_in[0]
            else:
                m = SPPF(c1, c2, int(args[1]) if len(args) > 1 else 5)
                stride = s_in[0]
            c_out = c2
        elif name in {"nn.Upsample", "Upsample"}:
            factor = int(args[1]) if len(args) > 1 else 2
            if len(args) > 2 and args[2] != "nearest":
                raise InvalidInputError(
                    f"model config: layer {i} upsample mode {args[2]!r} (only 'nearest')",
                    argument=where,
                )
            m = Upsample(factor)
            c_out = c_in[0]
            stride = max(s_in[0] // factor, 1)
        elif name == "Concat":
            m = Concat(int(args[0]) if args else 1)
            c_out = sum(c_in)
            stride = s_in[0]
        else:  # Detect
            if i != len(rows) - 1:
                raise InvalidInputError(
                    "model config: Detect must be the last layer", argument=where
                )
            m = Detect(cfg.nc, c_in, reg_max=cfg.reg_max)
            m.stride.copy_(torch.tensor([float(s) for s in s_in]))
            c_out, stride = 0, 0
        m.i, m.f, m.type = i, f, name  # type: ignore[assignment]
        save.extend(j % i for j in src if j != -1)
        layers.append(m)
        ch.append(c_out)
        strides.append(stride)
    return layers, sorted(set(save)), ch, strides


def run_layers(layers: nn.ModuleList, save: Any, x: Tensor) -> Any:
    """Run YOLO layers in order, each fed from ``m.f`` (-1: the previous layer; indices: saved outputs).

    Args:
        layers: The layers, each with ``f`` (input indices) and ``i`` (its index).
        save: Indices of the layers whose outputs later layers read.
        x: The network input.

    Returns:
        The last layer's output.
    """
    y: list[Tensor | None] = []
    out: Any = x
    for m in layers:
        f: Any = m.f
        if f != -1:
            out = y[f] if isinstance(f, int) else [out if j == -1 else y[j] for j in f]
        out = m(out)
        y.append(out if m.i in save else None)
    return out


class YoloV8(nn.Module):
    """The YOLOv8 detection model (ultralytics ``DetectionModel`` equivalent).

    Attributes:
        model: The layers, ``model.{i}`` as in ultralytics (an ``nn.ModuleList``).
        stride: ``(nl,)`` float tensor of the head strides in pixels, ``[8, 16, 32]``.
        nc: Number of classes.
        reg_max: DFL bins per box side (16).
        config: The :class:`ModelConfig` it was built from.
        save: Indices of layers whose outputs are consumed later.
    """

    stride: Tensor

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        if config.nc < 1:
            raise InvalidInputError(f"nc: must be >= 1, got {config.nc}", argument="nc")
        if not (config.depth > 0 and config.width > 0 and config.max_channels >= 8):
            raise InvalidInputError(
                f"depth/width/max_channels: must be positive, got {config.depth}, {config.width}, "
                f"{config.max_channels}",
                argument="width",
            )
        self.config = config
        layers, self.save, self.channels, _ = _parse_layers(config)
        self.model = nn.ModuleList(layers)
        head = self.model[-1]
        if not isinstance(head, Detect):
            raise InvalidInputError("model config: the last layer must be Detect", argument="head")
        self.register_buffer("stride", head.stride.clone(), persistent=False)
        self.nc = config.nc
        self.reg_max = config.reg_max
        self.fused = False

    @property
    def head(self) -> Detect:
        """The ``Detect`` layer.

        Raises:
            AttributeError: If the last layer is not a ``Detect`` (so ``hasattr`` and
                ``torch.jit``'s attribute inspection see "no head" rather than a crash).
        """
        head = self.model[-1] if len(self.model) else None
        if not isinstance(head, Detect):
            raise AttributeError(f"head: the last layer is {type(head).__name__}, not Detect")
        return head

    def forward(self, x: Tensor) -> list[Tensor] | Tensor:
        """Run the network.

        Args:
            x: (B, 3, H, W) float input in [0, 1], RGB; ``H`` and ``W`` multiples of the largest stride.

        Returns:
            Training mode: list of ``(B, 4 * reg_max + nc, H / s, W / s)`` per stride. Eval mode:
            ``(B, 4 + nc, N)`` decoded boxes (``cx, cy, w, h`` pixels) and class scores.
        """
        result: list[Tensor] | Tensor = run_layers(self.model, self.save, x)
        return result

    def fuse(self) -> YoloV8:
        """Fold every BatchNorm into its convolution, in place (inference only); returns ``self``."""
        for m in self.modules():
            if isinstance(m, Conv):
                m.fuse()
        self.fused = True
        return self.eval()

    def set_channels_last(self, enabled: bool = True) -> YoloV8:
        """Switch the weights to channels-last (``True``) or contiguous memory format; returns ``self``."""
        fmt = torch.channels_last if enabled else torch.contiguous_format
        self.to(memory_format=fmt)  # type: ignore[call-overload]
        return self

    def initialize_weights(self) -> None:
        """Ultralytics' init for training from scratch: BN eps/momentum and the head bias prior."""
        for m in self.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.eps, m.momentum = _BN_EPS, _BN_MOMENTUM
        self.head.bias_init()

    def num_parameters(self) -> int:
        """Total number of parameter elements."""
        return sum(p.numel() for p in self.parameters())


def build_model(
    scale: str | None = "n",
    nc: int = 80,
    *,
    depth: float | None = None,
    width: float | None = None,
    max_channels: int | None = None,
    reg_max: int = 16,
) -> YoloV8:
    """Build a randomly initialised YOLOv8 detection network.

    Args:
        scale: ``"n" | "s" | "m" | "l" | "x"``; ``None`` needs all of ``depth``, ``width`` and
            ``max_channels``.
        nc: Number of classes.
        depth: Override of the scale's depth multiple (e.g. ``0.2``).
        width: Override of the scale's width multiple (e.g. ``0.125`` for a model smaller than n).
        max_channels: Override of the scale's channel cap.
        reg_max: DFL bins per side.

    Returns:
        A :class:`YoloV8` in training mode, with ultralytics' initialisation (head bias prior).

    Raises:
        InvalidInputError: For an unknown scale, ``nc < 1`` or non-positive multiples.

    Examples:
        >>> m = build_model("n", nc=1)
        >>> m.stride.tolist(), m.nc, m.reg_max
        ([8.0, 16.0, 32.0], 1, 16)
    """
    if isinstance(nc, bool) or not isinstance(nc, int) or nc < 1:
        raise InvalidInputError(f"nc: must be an integer >= 1, got {nc!r}", argument="nc")
    if scale is not None and scale not in SCALES:
        raise InvalidInputError(
            f"scale: expected one of {sorted(SCALES)} or None, got {scale!r}", argument="scale"
        )
    if scale is None and None in (depth, width, max_channels):
        raise InvalidInputError("scale: None needs depth, width and max_channels", argument="scale")
    base = SCALES[scale] if scale is not None else (0.0, 0.0, 0)
    custom = any(v is not None for v in (depth, width, max_channels))
    cfg = ModelConfig(
        nc=nc,
        depth=float(depth) if depth is not None else base[0],
        width=float(width) if width is not None else base[1],
        max_channels=int(max_channels) if max_channels is not None else base[2],
        scale=None if custom else scale,
        reg_max=reg_max,
    )
    model = YoloV8(cfg)
    model.initialize_weights()
    return model


def clone_model(model: YoloV8) -> YoloV8:
    """Deep copy of ``model`` (weights included)."""
    return copy.deepcopy(model)


# ------------------------------------------------------------------------------------------------
# model size from metadata, checked before a weight is allocated
# ------------------------------------------------------------------------------------------------
_ARG_TYPES = (int, float, bool, str, type(None))
_MAX_ARGS = 16


def check_model_config(
    cfg: ModelConfig, *, limits: LoadLimits = DEFAULT_LIMITS, where: str = "model"
) -> None:
    """Check an architecture read from a file against ``limits``, without building anything.

    Checks ``nc`` (``max_classes``), ``reg_max`` (``max_reg_max``), the depth and width multiples
    (``max_depth_multiple``, ``max_width_multiple``), the channel cap (``max_channels``), the
    scale letter, and each ``[from, n, module, args]`` row: the row count (``max_layers``), the
    module names, the argument types and string lengths (``max_string_length``) and the blocks
    the repeats make after the depth multiple (``max_blocks``).

    Raises:
        CheckpointError: ``MODEL_LIMIT`` / ``METADATA_LIMIT`` over a limit, ``METADATA`` for a
            mistyped value, ``UNSUPPORTED`` for a module this library does not build.
    """

    def over(what: str, fld: str, got: float, lim: float, kind: CheckpointFailure) -> None:
        raise limit_error(where, what, fld, got, lim, kind)

    def bad(msg: str) -> None:
        raise CheckpointError(f"{where}: {msg}", failure=CheckpointFailure.METADATA)

    model_lim = CheckpointFailure.MODEL_LIMIT
    for key, v, lo in (
        ("nc", cfg.nc, 1),
        ("reg_max", cfg.reg_max, 1),
        ("max_channels", cfg.max_channels, 8),
    ):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            bad(f"model {key} must be an integer >= {lo}, got {_short_repr(v)}")
    if cfg.nc > limits.max_classes:
        over("the number of classes (nc)", "max_classes", cfg.nc, limits.max_classes, model_lim)
    if cfg.reg_max > limits.max_reg_max:
        over("reg_max", "max_reg_max", cfg.reg_max, limits.max_reg_max, model_lim)
    if cfg.max_channels > limits.max_channels:
        over(
            "the channel cap (max_channels)",
            "max_channels",
            cfg.max_channels,
            limits.max_channels,
            model_lim,
        )
    multiples: tuple[tuple[str, Any, str, float], ...] = (
        ("depth multiple", cfg.depth, "max_depth_multiple", limits.max_depth_multiple),
        ("width multiple", cfg.width, "max_width_multiple", limits.max_width_multiple),
    )
    for key, v, fld, lim in multiples:
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float)
            or not (math.isfinite(v) and v > 0)
        ):
            bad(f"model {key} must be a positive number, got {_short_repr(v)}")
        if v > lim:
            over(f"the {key}", fld, v, lim, model_lim)
    if cfg.scale is not None and cfg.scale not in SCALES:
        bad(f"model scale must be one of {sorted(SCALES)} or null, got {_short_repr(cfg.scale)}")
    for part, rows in (("backbone", cfg.backbone), ("head", cfg.head)):
        if rows is not None and not isinstance(rows, list):
            bad(f"model {part} must be a list of rows, got {type(rows).__name__}")
    rows_all: list[Any] = (cfg.backbone if cfg.backbone is not None else YOLOV8_BACKBONE) + (
        cfg.head if cfg.head is not None else YOLOV8_HEAD
    )
    if len(rows_all) > limits.max_layers:
        over("the number of layers", "max_layers", len(rows_all), limits.max_layers, model_lim)
    blocks = 0
    for i, row in enumerate(rows_all):
        if not (isinstance(row, list | tuple) and len(row) == 4):
            bad(f"layer {i} is not [from, n, module, args]: {_short_repr(row)}")
        f, n, name, args = row
        if not isinstance(name, str) or len(name) > limits.max_string_length:
            bad(f"layer {i} module is not a short string: {_short_repr(name)}")
        if name not in _MODULES:
            raise CheckpointError(
                f"{where}: unsupported architecture: layer {i} uses {_short_repr(name)}; only the "
                f"YOLOv8 modules {sorted(_MODULES)} are supported",
                failure=CheckpointFailure.UNSUPPORTED,
            )
        src = f if isinstance(f, list) else [f]
        if not (1 <= len(src) <= limits.max_layers) or not all(type(j) is int for j in src):
            bad(f"layer {i} 'from' must be an integer or a list of integers: {_short_repr(f)}")
        if type(n) is not int or n < 1:
            bad(f"layer {i} repeats must be an integer >= 1: {_short_repr(n)}")
        if not isinstance(args, list) or len(args) > _MAX_ARGS:
            bad(f"layer {i} args must be a list of at most {_MAX_ARGS}: {_short_repr(args)}")
        for a in args:
            if not isinstance(a, _ARG_TYPES) or (isinstance(a, float) and not math.isfinite(a)):
                bad(
                    f"layer {i} has an argument that is not a finite number or string: {_short_repr(a)}"
                )
            if isinstance(a, str) and len(a) > limits.max_string_length:
                over(f"a string argument of layer {i}", "max_string_length", len(a),
                     limits.max_string_length, CheckpointFailure.METADATA_LIMIT)  # fmt: skip
        blocks += max(round(min(n, 10**9) * cfg.depth), 1) if n > 1 else n
        if blocks > limits.max_blocks:
            over("the blocks of the network (repeats after the depth multiple)", "max_blocks",
                 blocks, limits.max_blocks, model_lim)  # fmt: skip


def _meta_model(cfg: ModelConfig, *, fused: bool, where: str) -> YoloV8:
    try:
        with torch.device("meta"):
            model = YoloV8(cfg)
            if fused:
                model.fuse()
    except InvalidInputError as exc:
        raise CheckpointError(
            f"{where}: unsupported architecture: {exc}", failure=CheckpointFailure.UNSUPPORTED
        ) from exc
    except RAW_ERRORS as exc:  # e.g. a negative channel count or kernel in the architecture
        raise CheckpointError(
            f"{where}: unsupported architecture ({type(exc).__name__}: {str(exc)[:160]})",
            failure=CheckpointFailure.UNSUPPORTED,
        ) from exc
    return model


def planned_state_dict(
    cfg: ModelConfig, *, fused: bool, limits: LoadLimits = DEFAULT_LIMITS, where: str = "model"
) -> dict[str, torch.Size]:
    """The ``state_dict`` shapes of the network ``cfg`` describes, found without allocating it.

    :func:`check_model_config` first; then the network is built on the ``meta`` device (no
    storage) and its parameter and buffer elements (``max_parameters``) and layer channels
    (``max_channels``) are checked.

    Args:
        cfg: The architecture (from a file).
        fused: Whether the weights are of the fused network (no BatchNorm).
        limits: The limits.
        where: Name used in error messages.

    Returns:
        ``name -> shape`` of every entry the weights must hold.

    Raises:
        CheckpointError: ``MODEL_LIMIT`` over a limit; see :func:`check_model_config`.
    """
    check_model_config(cfg, limits=limits, where=where)
    model = _meta_model(cfg, fused=fused, where=where)
    sd = model.state_dict()
    total = sum(t.numel() for t in sd.values())
    if total > limits.max_parameters:
        raise limit_error(
            where, "the parameters of the described network", "max_parameters", total,
            limits.max_parameters, CheckpointFailure.MODEL_LIMIT,
        )  # fmt: skip
    widest = max(model.channels, default=0)
    if widest > limits.max_channels:
        raise limit_error(
            where, "the channels of a layer", "max_channels", widest, limits.max_channels,
            CheckpointFailure.MODEL_LIMIT,
        )  # fmt: skip
    return {k: v.shape for k, v in sd.items()}


@functools.lru_cache(maxsize=64)
def _standard_shapes(
    scale: str, nc: int, reg_max: int, fused: bool
) -> tuple[tuple[str, torch.Size], ...]:
    d, w, mc = SCALES[scale]
    cfg = ModelConfig(nc=nc, depth=d, width=w, max_channels=mc, scale=scale, reg_max=reg_max)
    sd = _meta_model(cfg, fused=fused, where=scale).state_dict()
    return tuple((k, v.shape) for k, v in sd.items())


def standard_config_for(
    shapes: Mapping[str, Sequence[int]],
    *,
    nc: int,
    reg_max: int,
    fused: bool,
    limits: LoadLimits = DEFAULT_LIMITS,
    where: str = "state_dict",
) -> ModelConfig | None:
    """The standard scale (n/s/m/l/x) whose ``state_dict`` has exactly these shapes, if any.

    The candidates are built on the ``meta`` device (and cached), so nothing is allocated; the
    key set is compared (with ``nc = 1``) before a candidate is built for ``nc``.

    Raises:
        CheckpointError: ``MODEL_LIMIT`` if ``nc`` or ``reg_max`` is over its limit.
    """
    if nc > limits.max_classes:
        raise limit_error(where, "the number of classes (nc)", "max_classes", nc,
                          limits.max_classes, CheckpointFailure.MODEL_LIMIT)  # fmt: skip
    if reg_max > limits.max_reg_max:
        raise limit_error(where, "reg_max", "max_reg_max", reg_max, limits.max_reg_max,
                          CheckpointFailure.MODEL_LIMIT)  # fmt: skip
    if nc < 1 or reg_max < 1:
        return None
    keys = set(shapes)
    for scale, (d, w, mc) in SCALES.items():
        if keys != {k for k, _ in _standard_shapes(scale, 1, reg_max, fused)}:
            continue
        ref = _standard_shapes(scale, nc, reg_max, fused)
        if all(tuple(shapes[k]) == tuple(v) for k, v in ref):
            return ModelConfig(
                nc=nc, depth=d, width=w, max_channels=mc, scale=scale, reg_max=reg_max
            )
    return None
