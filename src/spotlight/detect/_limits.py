"""Resource limits of the checkpoint readers (:class:`LoadLimits`) and the error they raise.

A checkpoint is outside input: a file of a few kilobytes must not be able to make the loader
allocate gigabytes or run for minutes. Every reader (the torch zip archive, its pickle, the tensors
rebuilt from it, the safetensors header and its JSON metadata, the architecture that metadata
describes) checks what the file asks for against one of these limits **before** it allocates,
and raises :class:`~spotlight.errors.CheckpointError` whose ``failure`` names the kind of limit
(``ARCHIVE_LIMIT``, ``PICKLE_LIMIT``, ``TENSOR_LIMIT``, ``MODEL_LIMIT``, ``METADATA_LIMIT``) and
whose message names the field (``LoadLimits.max_total_bytes`` …).

The defaults fit every real YOLOv8 checkpoint, n to x (and the P6 ``x6``), ultralytics training
checkpoints with their optimizer state included, with room to spare; the numbers of the largest
one, YOLOv8x, are quoted beside each field. They do not depend on the file's size, except where a
ratio says so: what a file can make the loader allocate is bounded by what it physically holds.
"""

from __future__ import annotations

import contextlib
import pickle
import struct
import zipfile
import zlib
from collections.abc import Iterator

from pydantic import Field

from spotlight._config import FrozenConfig
from spotlight.errors import CheckpointError, CheckpointFailure

__all__ = ["DEFAULT_LIMITS", "RAW_ERRORS", "LoadLimits", "limit_error", "typed_errors"]

_KiB = 1 << 10
_MiB = 1 << 20
_GiB = 1 << 30


class LoadLimits(FrozenConfig):
    """Limits every checkpoint reader enforces (pass as ``limits=`` to ``load_checkpoint``).

    Sizes are in bytes, counts in items. Exceeding one raises ``CheckpointError`` before the
    allocation it guards, with a ``failure`` of the limit's kind (in brackets below) and the
    field's name in the message.

    Attributes:
        max_total_bytes: [ARCHIVE_LIMIT] Sum of the declared uncompressed sizes of all members of
            a ``.pt`` zip archive. Default 2 GiB. YOLOv8x: 137 MB as ultralytics releases it
            (fp16), about 410 MB as a ``last.pt`` with AdamW state, 820 MB as an fp32 state_dict
            plus fp32 optimizer state.
        max_member_bytes: [ARCHIVE_LIMIT] Uncompressed size of one archive member. Default 1 GiB
            (YOLOv8x's largest tensor is 7.4 MB; torch writes one member per storage).
        max_members: [ARCHIVE_LIMIT] Members of the archive. Default 65 536 (the zip format's
            limit without zip64; YOLOv8x has about 400, a training checkpoint about 1 300).
        max_compression_ratio: [ARCHIVE_LIMIT] Largest ``uncompressed / compressed`` size of a
            deflated member (plus 1 KiB of slack for tiny members); a stored member must declare
            equal sizes, and every member's data must lie inside the file, with no two members
            sharing bytes. ``torch.save`` never compresses; re-zipped weights deflate about
            1.1:1 and a pickle about 5:1, while zip bombs reach 1000:1. Default 100.
        max_pickle_bytes: [PICKLE_LIMIT] Size of ``data.pkl``. Default 64 MiB (YOLOv8n's is
            98 KB, YOLOv8x's about 150 KB; the tensors are separate members).
        max_pickle_ops: [PICKLE_LIMIT] Pickle opcodes; each can create an object of up to a few
            hundred bytes from one byte of file, and the pre-scan costs about 1.5 µs per opcode.
            Default 300 000 (YOLOv8n: 38 000; x has 1.6 times n's modules, and old ultralytics
            checkpoints hold the model twice, as ``model`` and ``ema``: about 125 000).
        max_nesting_depth: [PICKLE_LIMIT for pickles, METADATA_LIMIT for JSON] Nesting of
            containers built by the unpickler or parsed from JSON metadata, and of the module
            tree; deeper data makes Python recurse in ``hash``/``repr``/``==`` (a tuple nested
            300 000 deep crashes the interpreter when hashed). Default 64 (YOLOv8 pickles: 25,
            spotlight metadata: 5).
        max_container_len: [PICKLE_LIMIT] Length of the argument of every allow-listed callable
            that builds a container (``set``, ``frozenset``, ``bytearray``, ``OrderedDict``,
            ``torch.Size``), and of the ``names`` list. ``range`` and tensors are refused as
            such arguments: they would expand a few bytes into any size. Default 1 000 000.
        max_tensor_dims: [TENSOR_LIMIT] Dimensions of one tensor. Default 16 (real: at most 4).
        max_view_expansion: [TENSOR_LIMIT] Elements of all the tensors rebuilt over one storage,
            summed, as a multiple of the storage's elements. At 1.0 no tensor (or group of
            tensors) can cover more elements than the file stores for it, so zero-stride or
            overlapping views cannot expand a small storage into a large tensor on conversion.
            Default 1.0 (real checkpoints give every tensor its own storage).
        max_modules: [MODEL_LIMIT] Module placeholders walked to collect the ``state_dict``
            (shared modules count each time they are reached). Default 10 000 (YOLOv8x: 450).
        max_parameters: [MODEL_LIMIT] Parameter elements of the network the metadata describes,
            counted on the ``meta`` device before any weight is allocated. Default 200 000 000
            (YOLOv8x: 68.2 M, YOLOv8x6: 97 M).
        max_layers: [MODEL_LIMIT] Rows (``[from, n, module, args]``) of the architecture.
            Default 64 (YOLOv8: 23, P6 variants: 30).
        max_blocks: [MODEL_LIMIT] Blocks of the network: the repeats of every row after the
            depth multiple, summed (this bounds the time to build it). Default 256 (YOLOv8x: 45).
        max_depth_multiple: [MODEL_LIMIT] Depth multiple (``scales[s][0]``). Default 4.0
            (YOLOv8: 0.33 to 1.0).
        max_width_multiple: [MODEL_LIMIT] Width multiple (``scales[s][1]``). Default 4.0
            (YOLOv8: 0.25 to 1.25).
        max_channels: [MODEL_LIMIT] The architecture's channel cap (``scales[s][2]``) and the
            output channels of any layer. Default 8192 (YOLOv8: cap 1024; YOLOv8x's widest layer,
            a concat, has 1 280).
        max_classes: [MODEL_LIMIT] Classes (``nc``), class names included. Default 100 000
            (COCO: 80, LVIS: 1 203).
        max_reg_max: [MODEL_LIMIT] DFL bins per box side. Default 64 (YOLOv8: 16).
        max_header_bytes: [METADATA_LIMIT] The JSON header of a ``.safetensors`` file (tensor
            table plus metadata). Default 16 MiB (YOLOv8n: 34 KB, YOLOv8x: about 60 KB).
        max_metadata_bytes: [METADATA_LIMIT] The spotlight metadata JSON (in the header or the
            ``.json`` sidecar). Default 4 MiB (real: 1 to 5 KB; 100 000 class names fit).
        max_string_length: [METADATA_LIMIT] One string of the architecture (module names,
            arguments, the scale); a longer one is refused before it is parsed. Default 256
            (real: at most 11, ``"nn.Upsample"``).
    """

    max_total_bytes: int = Field(default=2 * _GiB, gt=0)
    max_member_bytes: int = Field(default=1 * _GiB, gt=0)
    max_members: int = Field(default=65_536, gt=0)
    max_compression_ratio: float = Field(default=100.0, ge=1.0)
    max_pickle_bytes: int = Field(default=64 * _MiB, gt=0)
    max_pickle_ops: int = Field(default=300_000, gt=0)
    max_nesting_depth: int = Field(default=64, gt=0)
    max_container_len: int = Field(default=1_000_000, gt=0)
    max_tensor_dims: int = Field(default=16, gt=0)
    max_view_expansion: float = Field(default=1.0, ge=1.0)
    max_modules: int = Field(default=10_000, gt=0)
    max_parameters: int = Field(default=200_000_000, gt=0)
    max_layers: int = Field(default=64, gt=0)
    max_blocks: int = Field(default=256, gt=0)
    max_depth_multiple: float = Field(default=4.0, gt=0)
    max_width_multiple: float = Field(default=4.0, gt=0)
    max_channels: int = Field(default=8192, ge=8)
    max_classes: int = Field(default=100_000, gt=0)
    max_reg_max: int = Field(default=64, gt=0)
    max_header_bytes: int = Field(default=16 * _MiB, gt=0)
    max_metadata_bytes: int = Field(default=4 * _MiB, gt=0)
    max_string_length: int = Field(default=256, gt=0)


#: The limits used when a reader is given none.
DEFAULT_LIMITS = LoadLimits()

_SLACK_BYTES = 1 * _KiB  # deflated members this small are never a bomb


def limit_error(
    where: str, what: str, field: str, got: float, limit: float, kind: CheckpointFailure
) -> CheckpointError:
    """The error for ``what`` (``got``) over ``LoadLimits.<field>`` (``limit``) in ``where``."""
    return CheckpointError(
        f"{where}: {what} is {got:,}, over LoadLimits.{field} = {limit:,} (pass a larger "
        f"limits=LoadLimits({field}=...) if the file is trusted)",
        failure=kind,
    )


#: What a reader may raise on a hostile file besides ``CheckpointError``; :func:`typed_errors`
#: turns each into a ``CheckpointError`` (``RecursionError`` is a ``RuntimeError``,
#: ``ZeroDivisionError`` and ``OverflowError`` are ``ArithmeticError``s).
RAW_ERRORS: tuple[type[BaseException], ...] = (
    MemoryError,
    EOFError,
    RuntimeError,
    ValueError,
    TypeError,
    ArithmeticError,
    LookupError,
    AttributeError,
    OSError,
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    struct.error,
    zlib.error,
    pickle.UnpicklingError,
)


def _short(exc: BaseException) -> str:
    try:
        text = str(exc)
    except RAW_ERRORS:  # a str() that recurses or fails is not worth reporting
        text = "?"
    return text if len(text) <= 200 else text[:200] + "…"


@contextlib.contextmanager
def typed_errors(where: str) -> Iterator[None]:
    """Re-raise every :data:`RAW_ERRORS` escaping the block as a ``CheckpointError`` (CORRUPT).

    ``SpotlightError`` subclasses pass through unchanged. ``MemoryError`` says so in the message:
    the limits are meant to stop a file before that point, so it means the limits were raised
    above what this machine has.
    """
    from spotlight.errors import SpotlightError

    try:
        yield
    except SpotlightError:
        raise
    except MemoryError as exc:
        raise CheckpointError(
            f"{where}: ran out of memory while loading (the LoadLimits in use allow more than "
            "this machine has)",
            failure=CheckpointFailure.CORRUPT,
        ) from exc
    except RAW_ERRORS as exc:
        raise CheckpointError(
            f"{where}: corrupt checkpoint ({type(exc).__name__}: {_short(exc)})",
            failure=CheckpointFailure.CORRUPT,
        ) from exc
