"""Restricted unpickling of torch zip archives: tensors, containers and inert module placeholders.

Ultralytics ``.pt`` files are torch zip archives whose ``data.pkl`` pickles a whole
``DetectionModel``. ``torch.load(weights_only=False)`` would import ultralytics and run whatever the
pickle asks for. Here the pickle is read by :class:`RestrictedUnpickler`, which resolves only

* tensor rebuilding (``torch._utils._rebuild_tensor_v2``/``_rebuild_parameter``, replaced by local
  bounds-checked versions), storage types, ``torch.Size``, torch dtypes,
* plain containers (``collections.OrderedDict``, ``set``, ``frozenset``, ``slice``, ``range``) and
  ``_codecs.encode``,
* module classes of ``ultralytics.*`` and ``torch.nn.modules.*``, and a few ``numpy`` and ``pathlib``
  names, all mapped to **inert placeholder classes** that only record their pickled state,

and refuses every other global with :class:`~spotlight.errors.UnsafeCheckpointError`. Nothing from the
file is ever called except those functions.
"""

from __future__ import annotations

import collections
import io
import math
import pickle
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import torch
from torch import Tensor

from spotlight.errors import CheckpointError, CheckpointFailure, UnsafeCheckpointError

__all__ = ["Placeholder", "RestrictedUnpickler", "read_torch_pickle", "unpickle_bytes"]

_STORAGE_DTYPES: dict[str, torch.dtype] = {
    "HalfStorage": torch.float16,
    "FloatStorage": torch.float32,
    "DoubleStorage": torch.float64,
    "BFloat16Storage": torch.bfloat16,
    "LongStorage": torch.int64,
    "IntStorage": torch.int32,
    "ShortStorage": torch.int16,
    "CharStorage": torch.int8,
    "ByteStorage": torch.uint8,
    "BoolStorage": torch.bool,
    "UntypedStorage": torch.uint8,
}
_TORCH_DTYPES: dict[str, torch.dtype] = {
    name: getattr(torch, name)
    for name in (
        "float16",
        "float32",
        "float64",
        "bfloat16",
        "int64",
        "int32",
        "int16",
        "int8",
        "uint8",
        "bool",
        "half",
        "float",
        "double",
        "long",
        "int",
    )
}


# ------------------------------------------------------------------------------------------------
# restricted unpickling
# ------------------------------------------------------------------------------------------------
class Placeholder:
    """Inert stand-in for a pickled class instance: records constructor args and state only."""

    qualname: ClassVar[str] = "?"

    def __new__(cls, *args: Any, **kwargs: Any) -> Placeholder:
        obj = object.__new__(cls)
        obj.__dict__["_args"] = args
        obj.__dict__["_state"] = {}
        return obj

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.__dict__["_args"] = args
        self.__dict__["_kwargs"] = kwargs

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, tuple) and len(state) == 2 and isinstance(state[1], dict | None):
            state = state[0]
        self.__dict__["_state"] = state if isinstance(state, dict) else {"_value": state}

    @property
    def state(self) -> dict[str, Any]:
        """The pickled ``__dict__`` (``{}`` when there was none)."""
        st = self.__dict__.get("_state", {})
        return st if isinstance(st, dict) else {}

    def __repr__(self) -> str:
        return f"<placeholder {self.qualname}>"


@dataclass(frozen=True)
class _StorageType:
    dtype: torch.dtype


def _codecs_encode(obj: Any, encoding: str = "utf-8", errors: str = "strict") -> bytes:
    if not isinstance(obj, str) or encoding.lower() not in {"latin1", "latin-1", "utf-8", "utf8"}:
        raise UnsafeCheckpointError(
            "refusing _codecs.encode with unexpected arguments", global_name="_codecs.encode"
        )
    return obj.encode(encoding, errors)


def _path_as_str(*parts: Any) -> str:
    return "/".join(str(p) for p in parts)


def _rebuild_tensor(
    storage: Any,
    storage_offset: Any,
    size: Any,
    stride: Any,
    requires_grad: Any = False,
    backward_hooks: Any = None,
    metadata: Any = None,
) -> Tensor:
    if not isinstance(storage, Tensor) or storage.dim() != 1:
        raise CheckpointError(
            "corrupt checkpoint: tensor without a storage", failure=CheckpointFailure.CORRUPT
        )
    try:
        offset = int(storage_offset)
        shape = tuple(int(s) for s in size)
        strides = tuple(int(s) for s in stride)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(
            "corrupt checkpoint: bad tensor size/stride", failure=CheckpointFailure.CORRUPT
        ) from exc
    if len(shape) != len(strides) or offset < 0 or any(s < 0 for s in shape + strides):
        raise CheckpointError(
            "corrupt checkpoint: bad tensor size/stride", failure=CheckpointFailure.CORRUPT
        )
    if math.prod(shape) > 0:
        last = offset + sum((n - 1) * st for n, st in zip(shape, strides, strict=True))
        if last >= storage.numel():
            raise CheckpointError(
                "corrupt checkpoint: tensor exceeds its storage", failure=CheckpointFailure.CORRUPT
            )
    elif offset > storage.numel():
        raise CheckpointError(
            "corrupt checkpoint: tensor exceeds its storage", failure=CheckpointFailure.CORRUPT
        )
    return storage.as_strided(shape, strides, offset)


def _rebuild_parameter(data: Any, requires_grad: Any = False, backward_hooks: Any = None) -> Tensor:
    if not isinstance(data, Tensor):
        raise CheckpointError(
            "corrupt checkpoint: parameter without a tensor", failure=CheckpointFailure.CORRUPT
        )
    return data


def _rebuild_parameter_with_state(
    data: Any, requires_grad: Any = False, backward_hooks: Any = None, state: Any = None
) -> Tensor:
    return _rebuild_parameter(data)


class RestrictedUnpickler(pickle.Unpickler):
    """A pickle reader that resolves only an allow-list of globals (see the module docstring).

    Args:
        file: The pickle stream.
        read_record: ``key -> bytes`` for the archive's storage records (``<prefix>/data/<key>``).
    """

    _SAFE: ClassVar[dict[tuple[str, str], Any]] = {
        ("collections", "OrderedDict"): collections.OrderedDict,
        ("builtins", "set"): set,
        ("__builtin__", "set"): set,
        ("builtins", "frozenset"): frozenset,
        ("__builtin__", "frozenset"): frozenset,
        ("_codecs", "encode"): _codecs_encode,
        ("torch", "Size"): torch.Size,
        ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
        ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
        ("torch._utils", "_rebuild_parameter_with_state"): _rebuild_parameter_with_state,
        ("pathlib", "PosixPath"): _path_as_str,
        ("pathlib", "WindowsPath"): _path_as_str,
        ("pathlib", "PurePosixPath"): _path_as_str,
        ("pathlib", "PureWindowsPath"): _path_as_str,
        ("torch", "device"): _path_as_str,  # only the name is kept
        ("builtins", "slice"): slice,
        ("builtins", "range"): range,
        ("builtins", "complex"): complex,
        ("builtins", "bytearray"): bytearray,
        ("__builtin__", "slice"): slice,
        ("__builtin__", "bytearray"): bytearray,
    }
    _NUMPY_INERT: ClassVar[set[str]] = {"_reconstruct", "scalar", "dtype", "ndarray"}

    def __init__(self, file: io.BufferedIOBase, read_record: Any) -> None:
        super().__init__(file)
        self._read_record = read_record
        self._storages: dict[str, Tensor] = {}
        self._placeholders: dict[str, type[Placeholder]] = {}
        self.globals_seen: set[str] = set()

    def _placeholder(self, qualname: str) -> type[Placeholder]:
        cls = self._placeholders.get(qualname)
        if cls is None:
            cls = type(qualname.rsplit(".", 1)[-1], (Placeholder,), {"qualname": qualname})
            self._placeholders[qualname] = cls
        return cls

    def find_class(self, module: str, name: str) -> Any:
        """Resolve ``module.name`` from the allow-list, else raise :class:`UnsafeCheckpointError`."""
        qual = f"{module}.{name}"
        self.globals_seen.add(qual)
        safe = self._SAFE.get((module, name))
        if safe is not None:
            return safe
        if module == "torch" and name in _STORAGE_DTYPES:
            return _StorageType(_STORAGE_DTYPES[name])
        if module == "torch" and name in _TORCH_DTYPES:
            return _TORCH_DTYPES[name]
        is_module_class = (
            module.startswith("ultralytics.") or module.startswith("torch.nn.modules.")
        ) and name.isidentifier()
        numpy_inert = module.split(".")[0] == "numpy" and name in self._NUMPY_INERT
        if is_module_class or numpy_inert:
            return self._placeholder(qual)
        raise UnsafeCheckpointError(
            f"checkpoint refused: the pickle references {qual!r}, which is not on the allow-list of "
            "tensor/container/module globals (loading it could run arbitrary code)",
            global_name=qual,
        )

    def persistent_load(self, pid: Any) -> Any:
        """Resolve a ``('storage', type, key, location, numel)`` record to a flat tensor."""
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"):
            raise CheckpointError(
                f"corrupt checkpoint: unexpected persistent id {pid!r:.80}",
                failure=CheckpointFailure.CORRUPT,
            )
        _, stype, key, _location, numel = pid
        if not isinstance(stype, _StorageType):
            raise CheckpointError(
                f"corrupt checkpoint: unknown storage type {stype!r:.80}",
                failure=CheckpointFailure.CORRUPT,
            )
        key = str(key)
        cached = self._storages.get(key)
        if cached is not None:
            return cached
        raw = self._read_record(key)
        itemsize = torch.empty((), dtype=stype.dtype).element_size()
        if not isinstance(numel, int) or numel < 0 or len(raw) < numel * itemsize:
            raise CheckpointError(
                f"corrupt checkpoint: storage {key} has {len(raw)} bytes, expected {numel} × {itemsize}",
                failure=CheckpointFailure.CORRUPT,
            )
        buf = bytearray(raw[: numel * itemsize])
        flat = (
            torch.frombuffer(buf, dtype=stype.dtype)
            if numel > 0
            else torch.empty(0, dtype=stype.dtype)
        )
        self._storages[key] = flat
        return flat


def read_torch_pickle(path: str | Path) -> Any:
    """Read the object pickled in a torch zip archive, resolving only allow-listed globals.

    Args:
        path: A file written by ``torch.save`` (zip format, torch >= 1.6).

    Returns:
        The unpickled object; class instances are :class:`Placeholder` subclasses.

    Raises:
        UnsafeCheckpointError: If the pickle references a global that is not allowed.
        CheckpointError: If the file is missing, not a torch zip archive, or corrupt.
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"checkpoint not found: {p}", failure=CheckpointFailure.NOT_FOUND)
    try:
        zf = zipfile.ZipFile(p)
    except zipfile.BadZipFile as exc:
        with p.open("rb") as fh:
            head = fh.read(2)
        hint = (
            " (this looks like a legacy pre-1.6 torch file or a bare pickle; re-save it with a "
            "current torch.save)"
            if head[:1] == b"\x80"
            else ""
        )
        raise CheckpointError(
            f"{p}: not a torch zip checkpoint (expected a zip archive with <name>/data.pkl){hint}",
            failure=CheckpointFailure.FORMAT,
        ) from exc
    with zf:
        names = zf.namelist()
        pkls = [n for n in names if n.endswith("/data.pkl") and n.count("/") == 1]
        if not pkls:
            what = (
                "a TorchScript archive"
                if any(n.endswith("/constants.pkl") for n in names)
                else "no data.pkl"
            )
            raise CheckpointError(
                f"{p}: not a torch checkpoint ({what}); expected <name>/data.pkl",
                failure=CheckpointFailure.FORMAT,
            )
        prefix = pkls[0][: -len("data.pkl")]
        order = f"{prefix}byteorder"
        if order in names and zf.read(order).strip() not in {b"little", b""}:
            raise CheckpointError(
                f"{p}: big-endian checkpoints are not supported",
                failure=CheckpointFailure.UNSUPPORTED,
            )
        member_names = set(names)

        def read_record(key: str) -> bytes:
            member = f"{prefix}data/{key}"
            if member not in member_names:
                raise CheckpointError(
                    f"{p}: corrupt checkpoint, storage record {member} missing",
                    failure=CheckpointFailure.CORRUPT,
                )
            return zf.read(member)

        try:
            data = zf.read(pkls[0])
        except (zipfile.BadZipFile, ValueError, OSError) as exc:
            raise CheckpointError(
                f"{p}: corrupt checkpoint ({type(exc).__name__}: {exc})",
                failure=CheckpointFailure.CORRUPT,
            ) from exc
        return unpickle_bytes(data, read_record, where=str(p))


def unpickle_bytes(
    data: bytes, read_record: Callable[[str], bytes], *, where: str = "<bytes>"
) -> Any:
    """Unpickle ``data`` with :class:`RestrictedUnpickler`; any failure becomes a CheckpointError.

    Args:
        data: The pickle stream (a torch archive's ``data.pkl``).
        read_record: ``key -> bytes`` of the archive's storage records.
        where: Name used in error messages.

    Raises:
        UnsafeCheckpointError: For a global outside the allow-list.
        CheckpointError: For a corrupt stream.
    """
    try:
        return RestrictedUnpickler(io.BytesIO(data), read_record).load()
    except CheckpointError:
        raise
    except (pickle.UnpicklingError, EOFError, zipfile.BadZipFile, ValueError, TypeError,
            AttributeError, IndexError, KeyError, RuntimeError, OverflowError,
            MemoryError) as exc:  # fmt: skip
        raise CheckpointError(
            f"{where}: corrupt checkpoint ({type(exc).__name__}: {exc})",
            failure=CheckpointFailure.CORRUPT,
        ) from exc
