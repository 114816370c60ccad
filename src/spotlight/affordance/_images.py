"""Image → bytes for a VLM request: RGB checks, aspect-preserving resize, PNG/JPEG, data URLs."""

from __future__ import annotations

import base64
from typing import Any, Literal, TypeAlias

import numpy as np

from spotlight._checks import as_rgb_image
from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError

__all__: list[str] = []

ImageFormat: TypeAlias = Literal["png", "jpeg"]

_MIME = {"png": "image/png", "jpeg": "image/jpeg"}


def check_rgb(name: str, image: Any) -> ImageU8:
    """Strict (H, W, 3) uint8 RGB check (no grayscale or RGBA conversion)."""
    return as_rgb_image(name, image, allow_gray=False, allow_rgba=False)


def resize_long_side(image: ImageU8, max_side: int, *, upscale: bool = True) -> ImageU8:
    """Resize so that the longer side is ``max_side`` pixels, keeping the aspect ratio.

    Downscaling uses area interpolation, upscaling bicubic. With ``upscale=False`` images that
    are already small enough are returned unchanged.
    """
    import cv2

    h, w = image.shape[:2]
    long_side = max(h, w)
    if long_side == max_side or (long_side < max_side and not upscale):
        return image
    scale = max_side / long_side
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC
    out = cv2.resize(image, size, interpolation=interp)
    return np.asarray(out, dtype=np.uint8)


def encode_image(
    image: ImageU8, *, image_format: ImageFormat = "png", jpeg_quality: int = 90
) -> tuple[str, bytes]:
    """Encode an RGB image; returns ``(mime_type, bytes)`` with the MIME type matching the bytes."""
    import cv2

    if image_format not in _MIME:
        raise InvalidInputError(
            f"image_format: expected 'png' or 'jpeg', got {image_format!r}", argument="image_format"
        )
    bgr = np.ascontiguousarray(image[:, :, ::-1])  # OpenCV writes BGR; our arrays are RGB
    ext = ".png" if image_format == "png" else ".jpg"
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if image_format == "jpeg" else []
    ok, buf = cv2.imencode(ext, bgr, params)
    if not ok:  # pragma: no cover - cv2 only fails on invalid input, which check_rgb excludes
        raise InvalidInputError("image: OpenCV could not encode the image", argument="image")
    return _MIME[image_format], bytes(buf.tobytes())


def sniff_mime(data: bytes) -> str | None:
    """MIME type from the magic bytes (PNG, JPEG, GIF, WebP), or None."""
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "image/png"
    if data.startswith(b"\xff\xd8\xff"):
        return "image/jpeg"
    if data[:6] in (b"GIF87a", b"GIF89a"):
        return "image/gif"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    return None


def data_url(mime: str, data: bytes) -> str:
    """``data:<mime>;base64,<…>``."""
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def image_digest_bytes(image: ImageU8) -> bytes:
    """Shape, dtype and raw pixels: the bytes a cache key hashes."""
    header = f"{image.shape}|{image.dtype.str}|".encode()
    return header + np.ascontiguousarray(image).tobytes()
