"""Pre- and post-processing shared by the PyTorch and ONNX detectors."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor

from spotlight._checks import as_rgb_image, check_in_range
from spotlight._typing import ImageU8
from spotlight.detect._nms import non_max_suppression
from spotlight.detect._preprocess import LetterboxInfo, letterbox, scale_boxes, to_input_tensor
from spotlight.detect._tile import detect_tiled
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection

__all__ = ["MAX_IMGSZ", "DetectorBase", "check_imgsz"]

logger = logging.getLogger(__name__)


def _check_int(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < low:
        raise InvalidInputError(
            f"{name}: expected an integer >= {low}, got {value!r}", argument=name
        )
    return int(value)


#: Largest inference size accepted for ``imgsz`` (each side, pixels). YOLOv8 is trained at 640
#: and run up to 1280-1920; 4096 is ample while bounding the letterbox and activations (a
#: 4096² input needs ~200 MB for the image tensor alone; 100000² would need ~120 GB).
MAX_IMGSZ = 4096


def check_imgsz(imgsz: Any, stride: int) -> tuple[int, int]:
    """``imgsz`` (an int or ``(h, w)``) as ``(h, w)`` rounded up to multiples of ``stride``.

    Raises:
        InvalidInputError: Naming ``imgsz`` for a non-integer, a side below 1 or above
            :data:`MAX_IMGSZ` (checked before anything is allocated).
    """
    if isinstance(imgsz, (tuple, list)) and len(imgsz) == 2:
        h, w = (_check_int("imgsz", v, 1) for v in imgsz)
    else:
        h = w = _check_int("imgsz", imgsz, 1)
    if max(h, w) > MAX_IMGSZ:
        raise InvalidInputError(
            f"imgsz: {imgsz!r} exceeds the largest inference size MAX_IMGSZ = {MAX_IMGSZ} px",
            argument="imgsz",
            expected=f"<= {MAX_IMGSZ}",
            got=imgsz,
        )
    out = (-(-h // stride) * stride, -(-w // stride) * stride)
    if out != (h, w):
        logger.warning("imgsz %s is not a multiple of stride %d; using %s", (h, w), stride, out)
    return out


class DetectorBase:
    """Shared pre-/post-processing of :class:`YoloDetector` and ``OnnxDetector``.

    Subclasses implement :meth:`_infer` (``(B, 3, h, w)`` float tensor → ``(B, 4 + nc, N)``).
    """

    _names: list[str]
    _stride: int

    @property
    def names(self) -> list[str]:
        """Class names, index = class id."""
        return list(self._names)

    @property
    def nc(self) -> int:
        """Number of classes."""
        return len(self._names)

    @property
    def stride(self) -> int:
        """Largest head stride in pixels (input sides must be multiples of it)."""
        return self._stride

    def _infer(self, x: Tensor) -> Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    def _fixed_input(self) -> tuple[int, int] | None:
        """``(h, w)`` when the backend only accepts one input size, else ``None``."""
        return None

    def _check_common(
        self,
        conf: Any,
        iou: Any,
        imgsz: Any,
        max_det: Any,
        classes: Any,
        agnostic: Any,
    ) -> tuple[float, float, tuple[int, int], int, list[int] | None]:
        c = check_in_range("conf", conf, 0.0, 1.0)
        i = check_in_range("iou", iou, 0.0, 1.0)
        size = check_imgsz(imgsz, self._stride)
        md = _check_int("max_det", max_det, 1)
        if not isinstance(agnostic, bool):
            raise InvalidInputError(
                f"agnostic: expected a bool, got {agnostic!r}", argument="agnostic"
            )
        cls_list: list[int] | None = None
        if classes is not None:
            if isinstance(classes, (int, np.integer)) and not isinstance(classes, bool):
                classes = [classes]
            try:
                cls_list = [int(_check_int("classes", k, 0)) for k in classes]
            except TypeError as exc:
                raise InvalidInputError(
                    f"classes: expected None or a sequence of class ids, got {classes!r}",
                    argument="classes",
                ) from exc
            bad = [k for k in cls_list if k >= self.nc]
            if bad:
                raise InvalidInputError(
                    f"classes: ids {bad} out of range for {self.nc} classes", argument="classes"
                )
        return c, i, size, md, cls_list

    def detect(
        self,
        rgb: ImageU8,
        *,
        conf: float = 0.25,
        iou: float = 0.7,
        imgsz: int | tuple[int, int] = 640,
        max_det: int = 300,
        classes: Sequence[int] | None = None,
        agnostic: bool = False,
        rect: bool = True,
        tile: int | None = None,
    ) -> list[Detection]:
        """Detect objects in one image, as ultralytics' ``predict()`` does.

        Args:
            rgb: (H, W, 3) uint8 **RGB** image; (H, W) grayscale and (H, W, 4) RGBA are converted.
                (Ultralytics' numpy convention is BGR: pass ``bgr[..., ::-1]`` from ``cv2.imread``.)
            conf: Confidence threshold in [0, 1] (strictly greater passes).
            iou: NMS IoU threshold in [0, 1].
            imgsz: Inference size ``S`` (or ``(h, w)``), rounded up to a multiple of the stride;
                at most ``MAX_IMGSZ`` (4096) per side.
            max_det: Maximum detections returned.
            classes: Keep only these class ids.
            agnostic: Class-agnostic NMS.
            rect: ``True``: letterbox pads only to a multiple of the stride (ultralytics' default
                ``rect`` inference); ``False``: pad to the full ``imgsz`` square.
            tile: Tiled inference for high-resolution frames: also run on overlapping
                ``tile × tile`` windows of the full-resolution image (native scale, 25 %
                overlap) and merge their boxes with the whole-frame pass at ``imgsz``, boxes cut
                by a window edge joined (see ``spotlight.detect._tile``); ``None``: off. An
                image that fits in one tile gets the plain pass.

        Returns:
            Detections in full-image pixel coordinates, clipped to the image, by descending score.
            Boxes that clipping leaves with zero width or height are dropped.

        Raises:
            InvalidInputError: For a non-uint8 or wrongly shaped image or out-of-range arguments.
        """
        if tile is not None:
            return self._detect_tiled(
                rgb, tile, conf=conf, iou=iou, imgsz=imgsz, max_det=max_det, classes=classes,
                agnostic=agnostic, rect=rect,
            )  # fmt: skip
        return self.detect_batch(
            [rgb],
            conf=conf,
            iou=iou,
            imgsz=imgsz,
            max_det=max_det,
            classes=classes,
            agnostic=agnostic,
            rect=rect,
        )[0]

    def detect_batch(
        self,
        images: Sequence[ImageU8],
        *,
        conf: float = 0.25,
        iou: float = 0.7,
        imgsz: int | tuple[int, int] = 640,
        max_det: int = 300,
        classes: Sequence[int] | None = None,
        agnostic: bool = False,
        rect: bool = True,
    ) -> list[list[Detection]]:
        """:meth:`detect` for several images; images whose letterbox has the same shape share a forward.

        Each image gets the result :meth:`detect` would give it alone, up to the float rounding of
        a batched convolution (unlike ultralytics, which switches a mixed-shape batch to square
        padding).

        Returns:
            One detection list per image (an empty batch gives ``[]``).
        """
        if isinstance(images, np.ndarray) and images.ndim == 4:
            images = list(images)
        if not isinstance(images, Sequence) or isinstance(images, (str, bytes, np.ndarray)):
            raise InvalidInputError(
                f"images: expected a sequence of images, got {type(images).__name__}",
                argument="images",
            )
        c, i, size, md, cls_list = self._check_common(conf, iou, imgsz, max_det, classes, agnostic)
        if not isinstance(rect, bool):
            raise InvalidInputError(f"rect: expected a bool, got {rect!r}", argument="rect")
        fixed = self._fixed_input()
        auto = rect
        if fixed is not None:  # a static-shape ONNX model: square letterbox to its size
            if size != fixed:
                logger.debug(
                    "backend has a fixed input %s; using it instead of imgsz %s", fixed, size
                )
            size, auto = fixed, False
        rgbs = [as_rgb_image(f"images[{k}]", im) for k, im in enumerate(images)]
        boxed = [letterbox(im, size, stride=self._stride, auto=auto) for im in rgbs]
        groups: dict[tuple[int, int], list[int]] = {}
        for k, (_, info) in enumerate(boxed):
            groups.setdefault(info.input_shape, []).append(k)
        results: list[list[Detection]] = [[] for _ in rgbs]
        for shape, members in groups.items():
            x = self._prepare([boxed[k][0] for k in members])
            raw = self._infer(x)
            nms_out = non_max_suppression(
                raw, c, i, classes=cls_list, agnostic=agnostic, max_det=md
            )
            for k, res in zip(members, nms_out, strict=True):
                results[k] = self._to_detections(res.det, shape, boxed[k][1])
        return results

    def _detect_tiled(self, rgb: ImageU8, tile: Any, **kw: Any) -> list[Detection]:
        """:meth:`detect` with ``tile`` set: windows, whole-frame pass, merged boxes."""
        t = _check_int("tile", tile, 32)
        _, i, _, md, _ = self._check_common(
            kw["conf"], kw["iou"], kw["imgsz"], kw["max_det"], kw["classes"], kw["agnostic"]
        )
        image = as_rgb_image("rgb", rgb)
        opts = {k: v for k, v in kw.items() if k != "imgsz"}

        def run(images: list[ImageU8], size: int | tuple[int, int]) -> list[list[Detection]]:
            return self.detect_batch(images, imgsz=size, **opts)

        return detect_tiled(run, image, tile=t, imgsz=kw["imgsz"], iou=i, max_det=md)

    def _device(self) -> torch.device:
        return torch.device("cpu")

    def _prepare(self, images: list[ImageU8]) -> Tensor:
        """Same-sized letterboxed (h, w, 3) uint8 RGB images → the backend's (B, 3, h, w) input."""
        return to_input_tensor(images, device=self._device())

    def _to_detections(
        self, det: Tensor, input_shape: tuple[int, int], info: LetterboxInfo
    ) -> list[Detection]:
        if det.numel() == 0:
            return []
        xyxy = scale_boxes(det[:, :4].float(), input_shape, info.orig_shape).cpu().numpy()
        scores = det[:, 4].float().cpu().numpy()
        cls = det[:, 5].cpu().numpy().astype(np.int64)
        out = []
        for (x1, y1, x2, y2), s, k in zip(
            xyxy.tolist(), scores.tolist(), cls.tolist(), strict=True
        ):
            if x2 > x1 and y2 > y1:
                out.append(
                    Detection(BBox(x1, y1, x2, y2), min(max(s, 0.0), 1.0), k, self._names[k])
                )
        return out
