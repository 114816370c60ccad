"""``YoloDetector``: a loaded YOLOv8 plus ultralytics-equivalent pre- and post-processing."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from spotlight.detect._base import DetectorBase, check_imgsz
from spotlight.detect._checkpoint import load_checkpoint, packaged_weights, save_safetensors
from spotlight.detect._fast import FastRunner, build_fast_model, model_fingerprint
from spotlight.detect._limits import DEFAULT_LIMITS, LoadLimits
from spotlight.detect._model import YoloV8, build_model
from spotlight.detect._onnx import export_onnx
from spotlight.detect._preprocess import check_batch
from spotlight.errors import InvalidInputError

__all__ = ["YoloDetector"]

logger = logging.getLogger(__name__)


class YoloDetector(DetectorBase):
    """A YOLOv8 detector in plain PyTorch.

    Args:
        model: The network (it is put in eval mode on ``device``).
        names: Class names (``len == model.nc``); default ``class0, class1, …``.
        device: Torch device for inference.
        channels_last: Use channels-last memory format (faster convolutions on CPU).
        imgsz: The image size the weights were trained at, when known (informational).
        fast: For a fused float32 model on the CPU, run inference through the fast path
            (``spotlight.detect._fast``: oneDNN conv + SiLU kernels with pre-packed weights, and a
            per-input-shape ``torch.jit.trace`` + ``freeze`` from the second call of a shape on).
            Same outputs up to float rounding (~1e-4 px); it falls back to the plain eager network
            wherever it cannot be used. ``False``: always the plain network.

    Examples:
        >>> det = YoloDetector.from_config(scale="n", nc=1, names=["light_switch"], seed=0)
        >>> det.names, det.nc, det.stride
        (['light_switch'], 1, 32)
    """

    def __init__(
        self,
        model: YoloV8,
        names: Sequence[str] | None = None,
        *,
        device: str | torch.device = "cpu",
        channels_last: bool = True,
        imgsz: int | None = None,
        fast: bool = True,
    ) -> None:
        if not isinstance(model, YoloV8):
            raise InvalidInputError(
                f"model: expected a YoloV8, got {type(model).__name__}", argument="model"
            )
        names = [f"class{k}" for k in range(model.nc)] if names is None else [str(n) for n in names]
        if len(names) != model.nc:
            raise InvalidInputError(
                f"names: {len(names)} names for a model with nc={model.nc}", argument="names"
            )
        self._names = names
        self._dev = torch.device(device)
        self._channels_last = bool(channels_last)
        self.model = model.eval().to(self._dev)
        if self._channels_last:
            self.model.set_channels_last(True)
        self._stride = int(self.model.stride.max())
        self.imgsz = imgsz
        if not isinstance(fast, bool):
            raise InvalidInputError(f"fast: expected a bool, got {fast!r}", argument="fast")
        self._fast = fast
        self._runner: FastRunner | None = None
        self._runner_key: tuple[Any, ...] | None = None

    def __getstate__(self) -> dict[str, Any]:
        # the fast-path runner (frozen TorchScript graphs) is a cache: rebuilt lazily after
        # unpickling or copying, never pickled
        state = self.__dict__.copy()
        state["_runner"] = state["_runner_key"] = None
        return state

    def __repr__(self) -> str:
        cfg = self.model.config
        return (
            f"YoloDetector(scale={cfg.scale or 'custom'}, nc={self.nc}, names={self._names[:4]}"
            f"{'…' if self.nc > 4 else ''}, fused={self.model.fused}, device={self._dev})"
        )

    # -- constructors -------------------------------------------------------------------------
    @classmethod
    def from_checkpoint(
        cls,
        path: str | Path,
        *,
        device: str | torch.device = "cpu",
        fuse: bool = True,
        channels_last: bool = True,
        fast: bool = True,
        limits: LoadLimits = DEFAULT_LIMITS,
    ) -> YoloDetector:
        """Load an ultralytics ``.pt`` (never executing pickled code) or a ``.safetensors`` checkpoint.

        Args:
            path: The checkpoint file.
            device: Torch device.
            fuse: Fold BatchNorm into the convolutions (faster; use ``False`` to fine-tune).
            channels_last: Channels-last memory format.
            fast: The fast CPU inference path of a fused model (see :class:`YoloDetector`).
            limits: What the file may make the loader allocate (:class:`LoadLimits`); the
                defaults fit every real YOLOv8 n–x checkpoint.

        Raises:
            UnsafeCheckpointError: If a ``.pt`` pickle references a global outside the allow-list.
            CheckpointError: For a missing/corrupt file, a non-detection task, mismatching weights
                or a file over one of ``limits`` (``failure`` names the kind of limit).
        """
        ck = load_checkpoint(path, limits=limits)
        if fuse:
            ck.model.fuse()
        return cls(
            ck.model, ck.names, device=device, channels_last=channels_last, imgsz=ck.imgsz,
            fast=fast,
        )  # fmt: skip

    @classmethod
    def from_config(
        cls,
        scale: str | None = "n",
        nc: int = 1,
        names: Sequence[str] | None = None,
        *,
        depth: float | None = None,
        width: float | None = None,
        max_channels: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> YoloDetector:
        """A randomly initialised detector (for training), see :func:`build_model`.

        Args:
            scale: ``"n" | "s" | "m" | "l" | "x"`` (or ``None`` with all three multiples).
            nc: Number of classes.
            names: Class names.
            depth: Depth multiple override.
            width: Width multiple override.
            max_channels: Channel cap override.
            seed: Seed of the weight initialisation (the global torch RNG is left untouched).
            device: Torch device.
        """
        with torch.random.fork_rng(devices=[]):
            if seed is not None:
                torch.manual_seed(int(seed))
            model = build_model(scale, nc, depth=depth, width=width, max_channels=max_channels)
        return cls(model, names, device=device, channels_last=False)

    @classmethod
    def default(cls, *, device: str | torch.device = "cpu", fuse: bool = True) -> YoloDetector:
        """The light-switch detector packaged with the library (``spotlight/detect/weights``).

        Raises:
            CheckpointError: If the packaged weights are not installed.
        """
        with packaged_weights() as p:
            return cls.from_checkpoint(p, device=device, fuse=fuse)

    # -- inference ----------------------------------------------------------------------------
    def _device(self) -> torch.device:
        return self._dev

    def _fast_runner(self, x: Tensor) -> FastRunner | None:
        """The fast-path runner for ``x``, rebuilt when the model's weights changed, or ``None``."""
        if not (
            self._fast
            and self.model.fused
            and not self.model.training
            and x.device.type == "cpu"
            and x.dtype == torch.float32
        ):
            return None
        key = model_fingerprint(self.model)
        if key != self._runner_key:
            fast = build_fast_model(self.model)
            self._runner = (
                None if fast is None else FastRunner(fast, channels_last=self._channels_last)
            )
            self._runner_key = key
        return self._runner

    def _infer(self, x: Tensor) -> Tensor:
        runner = self._fast_runner(x)
        if runner is not None:
            return runner(x)
        with torch.inference_mode():
            out = self.model(x)
        assert isinstance(out, Tensor)
        return out

    def forward_raw(self, x: Tensor) -> Tensor:
        """The eval-mode head output for a preprocessed batch.

        Args:
            x: (B, 3, H, W) float tensor in [0, 1], RGB; ``H`` and ``W`` multiples of :attr:`stride`.

        Returns:
            (B, 4 + nc, N) float32: rows 0-3 ``cx, cy, w, h`` in input pixels, rows ``4:`` class
            sigmoid scores; ``N = Σ (H/s)(W/s)`` over strides 8, 16, 32.

        Raises:
            InvalidInputError: For a non-tensor, wrong rank/channels, non-float dtype or sizes that
                are not multiples of the stride.
        """
        check_batch(x, self._stride)
        param = next(self.model.parameters())
        return self._infer(x.to(device=param.device, dtype=param.dtype))

    # -- model management ---------------------------------------------------------------------
    def fuse(self) -> YoloDetector:
        """Fold BatchNorm into the convolutions (in place); returns ``self``."""
        self.model.fuse()
        if self._channels_last:
            self.model.set_channels_last(True)
        return self

    def save(self, path: str | Path, *, half: bool = False) -> Path:
        """Write ``.safetensors`` with JSON metadata in its header and a ``<stem>.json`` sidecar.

        Args:
            path: Output path (``.safetensors`` appended if missing).
            half: Store float16 weights (half the size; loaded back as float32).

        Returns:
            The written path.
        """
        return save_safetensors(path, self.model, self._names, imgsz=self.imgsz, half=half)

    def export_onnx(
        self,
        path: str | Path,
        *,
        imgsz: int | tuple[int, int] = 640,
        dynamic: bool = True,
        opset: int = 17,
    ) -> Path:
        """Export the eval-mode network to ONNX (output ``(B, 4 + nc, N)``, no NMS in the graph).

        Args:
            path: Output ``.onnx`` path.
            imgsz: Example input size; the only accepted size when ``dynamic`` is False.
            dynamic: Dynamic batch, height and width.
            opset: ONNX opset.

        Returns:
            The written path. Class names and stride are stored in the model's metadata.
        """
        return export_onnx(
            self.model, self._names, path, imgsz=check_imgsz(imgsz, self._stride),
            dynamic=dynamic, opset=opset,
        )  # fmt: skip
