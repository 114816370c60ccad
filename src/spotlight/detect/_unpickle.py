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

Every step is bounded by a :class:`~spotlight.detect._limits.LoadLimits` (see there for the
numbers): the zip archive's members are checked against the bytes the file really holds before
one is read (:class:`TorchArchive`), the pickle is scanned opcode by opcode before it runs
(:func:`scan_pickle`: opcode count, memo indices, nesting depth), the container-building
callables check their argument's length, and each tensor view is checked against its storage.
"""

from __future__ import annotations

import collections
import io
import itertools
import math
import pickle
import pickletools
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import torch
from torch import Tensor

from spotlight.detect._limits import DEFAULT_LIMITS, LoadLimits, limit_error, typed_errors
from spotlight.errors import CheckpointError, CheckpointFailure, UnsafeCheckpointError

__all__ = [
    "Placeholder",
    "RestrictedUnpickler",
    "TorchArchive",
    "read_torch_pickle",
    "scan_pickle",
    "unpickle_bytes",
]

_ARCHIVE = CheckpointFailure.ARCHIVE_LIMIT
_PICKLE = CheckpointFailure.PICKLE_LIMIT
_TENSOR = CheckpointFailure.TENSOR_LIMIT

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
# the zip archive: every member checked against the bytes the file holds, read in bounded chunks
# ------------------------------------------------------------------------------------------------
_LOCAL_HEADER = 30  # bytes of a zip local file header before its name and extra field
_CHUNK = 1 << 20
_SLACK = 1 << 10


def _corrupt(msg: str) -> CheckpointError:
    return CheckpointError(msg, failure=CheckpointFailure.CORRUPT)


class TorchArchive:
    """A torch zip archive whose members are validated up front and read with bounded memory.

    On opening, before any member is read: the member count, each member's declared size, their
    sum, a stored member's declared sizes (equal), a deflated member's ratio, and that every
    member's data lies inside the file with no two members sharing bytes (an "overlapping"
    zip bomb) are checked against ``limits``. Reading decompresses 1 MiB at a time, so a member
    that inflates beyond its declared size costs at most that; its CRC is checked at the end.

    Args:
        path: The archive.
        limits: The limits (``max_members``, ``max_member_bytes``, ``max_total_bytes``,
            ``max_compression_ratio``).

    Raises:
        CheckpointError: ``FORMAT`` if it is not a zip archive, ``ARCHIVE_LIMIT`` over a limit,
            ``CORRUPT`` for inconsistent sizes or offsets, ``UNSUPPORTED`` for encrypted members
            or compression methods other than stored/deflated.
    """

    def __init__(self, path: Path, limits: LoadLimits = DEFAULT_LIMITS) -> None:
        self.path = path
        self.where = str(path)
        self.limits = limits
        self.zf = zipfile.ZipFile(path)
        try:
            self._check()
        except BaseException:
            self.zf.close()
            raise

    def _check(self) -> None:
        lim, where = self.limits, self.where
        infos = self.zf.infolist()
        if len(infos) > lim.max_members:
            raise limit_error(
                where, "the number of zip members", "max_members", len(infos), lim.max_members,
                _ARCHIVE,
            )  # fmt: skip
        end = int(getattr(self.zf, "start_dir", self.path.stat().st_size))
        total = 0
        spans: list[tuple[int, int, str]] = []
        for info in infos:
            name = info.filename
            if info.flag_bits & 0x1:
                raise CheckpointError(
                    f"{where}: zip member {name!r:.80} is encrypted",
                    failure=CheckpointFailure.UNSUPPORTED,
                )
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise CheckpointError(
                    f"{where}: zip member {name!r:.80} uses compression method "
                    f"{info.compress_type} (torch archives are stored or deflated)",
                    failure=CheckpointFailure.UNSUPPORTED,
                )
            if info.file_size > lim.max_member_bytes:
                raise limit_error(
                    where, f"the size of zip member {name!r:.80}", "max_member_bytes",
                    info.file_size, lim.max_member_bytes, _ARCHIVE,
                )  # fmt: skip
            total += info.file_size
            if total > lim.max_total_bytes:
                raise limit_error(
                    where, "the uncompressed size of the zip members", "max_total_bytes", total,
                    lim.max_total_bytes, _ARCHIVE,
                )  # fmt: skip
            if info.compress_type == zipfile.ZIP_STORED and info.file_size != info.compress_size:
                raise _corrupt(
                    f"{where}: stored zip member {name!r:.80} declares {info.file_size} bytes "
                    f"but holds {info.compress_size}"
                )
            if info.file_size > info.compress_size * lim.max_compression_ratio + _SLACK:
                raise limit_error(
                    where, f"the compression ratio of zip member {name!r:.80}",
                    "max_compression_ratio", round(info.file_size / max(info.compress_size, 1), 1),
                    lim.max_compression_ratio, _ARCHIVE,
                )  # fmt: skip
            start = info.header_offset
            stop = start + _LOCAL_HEADER + info.compress_size
            if start < 0 or stop > end:
                raise _corrupt(
                    f"{where}: zip member {name!r:.80} claims {info.compress_size} bytes at "
                    f"offset {start}, beyond the archive's data ({end} bytes)"
                )
            spans.append((start, stop, name))
        spans.sort()
        for (_, stop, a), (start, _, b) in itertools.pairwise(spans):
            if start < stop:
                raise _corrupt(f"{where}: zip members {a!r:.60} and {b!r:.60} share bytes")

    def names(self) -> list[str]:
        """The member names, in archive order."""
        return self.zf.namelist()

    def read(self, name: str) -> bytearray:
        """The bytes of member ``name`` (at most its validated declared size).

        Raises:
            CheckpointError: ``CORRUPT`` for a missing member, bad data or a CRC mismatch.
        """
        try:
            info = self.zf.getinfo(name)
        except KeyError as exc:
            raise _corrupt(f"{self.where}: zip member {name!r:.80} missing") from exc
        out = bytearray()
        try:
            with self.zf.open(info) as fh:
                while len(out) <= info.file_size:
                    chunk = fh.read(_CHUNK)
                    if not chunk:
                        break
                    out += chunk
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError) as exc:
            raise _corrupt(
                f"{self.where}: zip member {name!r:.80} is corrupt ({type(exc).__name__}: {exc})"
            ) from exc
        if len(out) != info.file_size:
            raise _corrupt(
                f"{self.where}: zip member {name!r:.80} holds {len(out)} bytes, declares "
                f"{info.file_size}"
            )
        return out

    def close(self) -> None:
        """Close the archive."""
        self.zf.close()

    def __enter__(self) -> TorchArchive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------------------------------------
# the pickle, scanned before it runs
# ------------------------------------------------------------------------------------------------
_PUT = {"PUT", "BINPUT", "LONG_BINPUT"}
_GET = {"GET", "BINGET", "LONG_BINGET"}
_MUTATE = {"APPEND", "APPENDS", "SETITEM", "SETITEMS", "ADDITEMS", "BUILD"}
_CALL = {"REDUCE", "NEWOBJ", "NEWOBJ_EX", "OBJ", "INST"}
_NEST = {
    "TUPLE", "TUPLE1", "TUPLE2", "TUPLE3", "LIST", "DICT", "FROZENSET",
    "EMPTY_LIST", "EMPTY_DICT", "EMPTY_SET", "EMPTY_TUPLE",
}  # fmt: skip


def scan_pickle(data: bytes | bytearray, *, where: str, limits: LoadLimits = DEFAULT_LIMITS) -> int:
    """Check a pickle stream before it is unpickled; returns its opcode count.

    Walks the opcodes (``pickletools.genops``, which runs nothing) and simulates the unpickler's
    stack with one number per item, the nesting depth of the object it will be. Checked:

    * the opcode count (``max_pickle_ops``): one byte of pickle can create an object of a few
      hundred bytes;
    * memo indices: CPython's unpickler sizes its memo array by the largest index, so a single
      ``LONG_BINPUT 0xffffffff`` would allocate and clear 32 GiB; an index may not exceed the
      opcodes read so far;
    * the nesting depth of every container built (``max_nesting_depth``): a tuple nested a few
      hundred thousand deep crashes the interpreter when hashed as a dict key.

    Raises:
        CheckpointError: ``PICKLE_LIMIT`` over a limit, ``CORRUPT`` for a malformed stream.
    """
    lim = limits
    if len(data) > lim.max_pickle_bytes:
        raise limit_error(
            where, "the pickle size", "max_pickle_bytes", len(data), lim.max_pickle_bytes, _PICKLE
        )
    stack: list[int] = []
    marks: list[int] = []
    memo: dict[int, int] = {}
    mark = pickletools.markobject
    n_ops = 0
    try:
        for op, arg, _pos in pickletools.genops(bytes(data)):
            n_ops += 1
            if n_ops > lim.max_pickle_ops:
                raise limit_error(
                    where, "the number of pickle opcodes", "max_pickle_ops", n_ops,
                    lim.max_pickle_ops, _PICKLE,
                )  # fmt: skip
            name = op.name
            if name in _PUT or name == "MEMOIZE":
                idx = len(memo) if name == "MEMOIZE" else int(arg or 0)
                if not 0 <= idx <= n_ops:
                    raise _corrupt(f"{where}: corrupt pickle, memo index {idx} out of range")
                memo[idx] = stack[-1]
                continue
            if name in _GET:
                stack.append(memo.get(int(arg or 0), 0))
                continue
            if name == "DUP":
                stack.append(stack[-1])
                continue
            popped: list[int] = []
            before = op.stack_before
            n_below = len(before)
            if mark in before:  # everything above the topmost mark is consumed at once
                n_below = before.index(mark)
                base = marks.pop()
                if base > len(stack):
                    raise IndexError("mark above the stack")
                popped.extend(stack[base:])
                del stack[base:]
            for _ in range(n_below):
                popped.append(stack.pop())
            if name in _MUTATE:  # the container is the first item consumed (the last popped)
                target, items = popped[-1], popped[:-1]
                depth = max([target, *(d + 1 for d in items)])
            elif name in _CALL:
                depth = max(popped, default=0)
            elif name in _NEST:
                depth = 1 + max(popped, default=0)
            else:
                depth = 0
            if depth > lim.max_nesting_depth:
                raise limit_error(
                    where, "the nesting depth of the pickled data", "max_nesting_depth", depth,
                    lim.max_nesting_depth, _PICKLE,
                )  # fmt: skip
            for sym in op.stack_after:
                if sym is mark:
                    marks.append(len(stack))
                else:
                    stack.append(depth)
    except (IndexError, ValueError, TypeError) as exc:  # stack underflow, a malformed opcode
        raise _corrupt(f"{where}: corrupt pickle ({type(exc).__name__}: {str(exc)[:120]})") from exc
    return n_ops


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
    if (
        not isinstance(obj, str)
        or not isinstance(encoding, str)
        or encoding.lower() not in {"latin1", "latin-1", "utf-8", "utf8"}
        or errors != "strict"
    ):
        raise UnsafeCheckpointError(
            "refusing _codecs.encode with unexpected arguments", global_name="_codecs.encode"
        )
    return obj.encode(encoding, errors)


_SIZED = (list, tuple, set, frozenset, dict, str, bytes, bytearray)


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


def _tensor_ints(where: str, limits: LoadLimits, what: str, value: Any) -> tuple[int, ...]:
    """A tensor's size or stride from the pickle: a short tuple of ints, else a typed error."""
    if not isinstance(value, list | tuple):
        raise _corrupt(f"{where}: corrupt checkpoint, tensor {what} is a {type(value).__name__}")
    if len(value) > limits.max_tensor_dims:
        raise limit_error(
            where, f"the dimensions of a tensor ({what})", "max_tensor_dims",
            len(value), limits.max_tensor_dims, _TENSOR,
        )  # fmt: skip
    if not all(type(v) is int for v in value):
        raise _corrupt(f"{where}: corrupt checkpoint, tensor {what} of non-integers")
    return tuple(value)


class RestrictedUnpickler(pickle.Unpickler):
    """A pickle reader that resolves only an allow-list of globals (see the module docstring).

    The container-building callables on the allow-list (``set``, ``frozenset``, ``bytearray``,
    ``collections.OrderedDict``, ``torch.Size``) are wrapped: their argument must be a container
    the pickle itself built (not a ``range`` or a tensor, which would expand a few bytes into any
    size) and no longer than ``limits.max_container_len``. Tensors are rebuilt over the
    archive's storages only, with at most ``limits.max_tensor_dims`` dimensions, inside their
    storage, and all views of one storage together at most ``limits.max_view_expansion`` times
    its elements.

    Args:
        file: The pickle stream (scan it with :func:`scan_pickle` first).
        read_record: ``key -> bytes`` for the archive's storage records (``<prefix>/data/<key>``).
        limits: The limits.
        where: Name used in error messages.
    """

    _SAFE: ClassVar[dict[tuple[str, str], Any]] = {
        ("_codecs", "encode"): _codecs_encode,
        ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
        ("torch._utils", "_rebuild_parameter_with_state"): _rebuild_parameter_with_state,
        ("builtins", "slice"): slice,
        ("builtins", "range"): range,
        ("builtins", "complex"): complex,
        ("__builtin__", "slice"): slice,
    }
    #: allow-listed globals resolved to bound methods of the unpickler (they need its limits).
    _BOUNDED: ClassVar[dict[tuple[str, str], str]] = {
        ("collections", "OrderedDict"): "_ordered_dict",
        ("builtins", "set"): "_set",
        ("__builtin__", "set"): "_set",
        ("builtins", "frozenset"): "_frozenset",
        ("__builtin__", "frozenset"): "_frozenset",
        ("builtins", "bytearray"): "_bytearray",
        ("__builtin__", "bytearray"): "_bytearray",
        ("torch", "Size"): "_torch_size",
        ("torch._utils", "_rebuild_tensor_v2"): "_rebuild_tensor",
        ("pathlib", "PosixPath"): "_path_as_str",
        ("pathlib", "WindowsPath"): "_path_as_str",
        ("pathlib", "PurePosixPath"): "_path_as_str",
        ("pathlib", "PureWindowsPath"): "_path_as_str",
        ("torch", "device"): "_path_as_str",  # only the name is kept
    }
    _NUMPY_INERT: ClassVar[set[str]] = {"_reconstruct", "scalar", "dtype", "ndarray"}

    def __init__(
        self,
        file: io.BufferedIOBase,
        read_record: Callable[[str], bytes | bytearray],
        *,
        limits: LoadLimits = DEFAULT_LIMITS,
        where: str = "<bytes>",
    ) -> None:
        super().__init__(file)
        self._read_record = read_record
        self._limits = limits
        self._where = where
        self._storages: dict[str, Tensor] = {}
        self._storage_ids: dict[int, list[int]] = {}  # id(flat) -> [numel, elements viewed]
        self._placeholders: dict[str, type[Placeholder]] = {}
        self.globals_seen: set[str] = set()

    # -- bounded callables ------------------------------------------------------------------
    def _sized(self, what: str, arg: Any) -> Any:
        if not isinstance(arg, _SIZED):
            raise CheckpointError(
                f"{self._where}: corrupt checkpoint, {what}() of a {type(arg).__name__} "
                "(only containers the pickle builds are accepted)",
                failure=CheckpointFailure.CORRUPT,
            )
        if len(arg) > self._limits.max_container_len:
            raise limit_error(
                self._where, f"the length of a {what}()", "max_container_len", len(arg),
                self._limits.max_container_len, _PICKLE,
            )  # fmt: skip
        return arg

    def _set(self, *args: Any) -> set[Any]:
        return set(self._sized("set", args[0])) if args else set()

    def _frozenset(self, *args: Any) -> frozenset[Any]:
        return frozenset(self._sized("frozenset", args[0])) if args else frozenset()

    def _ordered_dict(self, *args: Any) -> collections.OrderedDict[Any, Any]:
        if len(args) > 1:
            raise _corrupt(
                f"{self._where}: corrupt checkpoint, OrderedDict() with {len(args)} args"
            )
        return (
            collections.OrderedDict(self._sized("OrderedDict", args[0]))
            if args
            else (collections.OrderedDict())
        )

    def _bytearray(self, *args: Any) -> bytearray:
        if not args:
            return bytearray()
        src = self._sized("bytearray", args[0])
        if isinstance(src, str):
            if len(args) != 2 or not isinstance(args[1], str):
                raise _corrupt(
                    f"{self._where}: corrupt checkpoint, bytearray(str) without encoding"
                )
            return bytearray(_codecs_encode(src, args[1]))
        if not isinstance(src, bytes | bytearray) or len(args) != 1:
            raise _corrupt(
                f"{self._where}: corrupt checkpoint, bytearray() of {type(src).__name__}"
            )
        return bytearray(src)

    def _torch_size(self, *args: Any) -> torch.Size:
        dims = args[0] if args else ()
        if not isinstance(dims, list | tuple) or len(args) > 1:
            raise _corrupt(
                f"{self._where}: corrupt checkpoint, torch.Size() of {type(dims).__name__}"
            )
        if len(dims) > self._limits.max_tensor_dims:
            raise limit_error(
                self._where, "the dimensions of a torch.Size", "max_tensor_dims", len(dims),
                self._limits.max_tensor_dims, _TENSOR,
            )  # fmt: skip
        if not all(type(d) is int for d in dims):
            raise _corrupt(f"{self._where}: corrupt checkpoint, torch.Size() of non-integers")
        return torch.Size(dims)

    def _path_as_str(self, *parts: Any) -> str:
        if len(parts) > 64 or not all(isinstance(p, str | int) for p in parts):
            raise _corrupt(f"{self._where}: corrupt checkpoint, a path or device of odd parts")
        return "/".join(str(p) for p in parts)

    def _rebuild_tensor(
        self,
        storage: Any,
        storage_offset: Any,
        size: Any,
        stride: Any,
        requires_grad: Any = False,
        backward_hooks: Any = None,
        metadata: Any = None,
    ) -> Tensor:
        acct = self._storage_ids.get(id(storage)) if isinstance(storage, Tensor) else None
        if acct is None:
            raise _corrupt(
                f"{self._where}: corrupt checkpoint, a tensor without an archive storage"
            )
        shape = _tensor_ints(self._where, self._limits, "size", size)
        strides = _tensor_ints(self._where, self._limits, "stride", stride)
        if type(storage_offset) is not int or len(shape) != len(strides):
            raise _corrupt(f"{self._where}: corrupt checkpoint, bad tensor offset/size/stride")
        offset = storage_offset
        if offset < 0 or any(s < 0 for s in shape + strides):
            raise _corrupt(f"{self._where}: corrupt checkpoint, bad tensor offset/size/stride")
        numel = math.prod(shape)
        storage_numel = acct[0]
        if numel > 0:
            last = offset + sum((n - 1) * st for n, st in zip(shape, strides, strict=True))
            if last >= storage_numel:
                raise _corrupt(f"{self._where}: corrupt checkpoint, a tensor exceeds its storage")
        elif offset > storage_numel:
            raise _corrupt(f"{self._where}: corrupt checkpoint, a tensor exceeds its storage")
        acct[1] += numel
        allowed = storage_numel * self._limits.max_view_expansion
        if acct[1] > allowed:
            raise limit_error(
                self._where, "the elements of the tensors over one storage (a zero-stride or "
                f"shared view; the storage holds {storage_numel:,})", "max_view_expansion",
                round(acct[1] / max(storage_numel, 1), 2), self._limits.max_view_expansion,
                _TENSOR,
            )  # fmt: skip
        view: Tensor = storage.as_strided(shape, strides, offset)
        return view

    # -- the pickle protocol -------------------------------------------------------------------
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
        bounded = self._BOUNDED.get((module, name))
        if bounded is not None:
            return getattr(self, bounded)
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
            raise _corrupt(f"corrupt checkpoint: unexpected persistent id {pid!r:.80}")
        _, stype, key, _location, numel = pid
        if not isinstance(stype, _StorageType):
            raise _corrupt(f"corrupt checkpoint: unknown storage type {stype!r:.80}")
        if not isinstance(key, str | int) or len(str(key)) > 64:
            raise _corrupt(f"corrupt checkpoint: bad storage key {key!r:.80}")
        key = str(key)
        cached = self._storages.get(key)
        if cached is not None:
            return cached
        itemsize = torch.empty((), dtype=stype.dtype).element_size()
        if type(numel) is not int or numel < 0:
            raise _corrupt(f"corrupt checkpoint: storage {key} has a bad size {numel!r:.40}")
        raw = self._read_record(key)  # bounded by the archive's checks
        if len(raw) < numel * itemsize:
            raise _corrupt(
                f"corrupt checkpoint: storage {key} has {len(raw)} bytes, expected {numel} × {itemsize}"
            )
        nbytes = numel * itemsize
        buf = (
            raw if (isinstance(raw, bytearray) and len(raw) == nbytes) else bytearray(raw[:nbytes])
        )
        flat = (
            torch.frombuffer(buf, dtype=stype.dtype)
            if numel > 0
            else torch.empty(0, dtype=stype.dtype)
        )
        self._storages[key] = flat
        self._storage_ids[id(flat)] = [numel, 0]
        return flat


def read_torch_pickle(path: str | Path, *, limits: LoadLimits = DEFAULT_LIMITS) -> Any:
    """Read the object pickled in a torch zip archive, resolving only allow-listed globals.

    Args:
        path: A file written by ``torch.save`` (zip format, torch >= 1.6).
        limits: Bounds on the archive, the pickle and the tensors (see :class:`LoadLimits`).

    Returns:
        The unpickled object; class instances are :class:`Placeholder` subclasses.

    Raises:
        UnsafeCheckpointError: If the pickle references a global that is not allowed.
        CheckpointError: If the file is missing, not a torch zip archive, corrupt, or over a
            limit (``failure`` ``ARCHIVE_LIMIT``, ``PICKLE_LIMIT`` or ``TENSOR_LIMIT``).
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"checkpoint not found: {p}", failure=CheckpointFailure.NOT_FOUND)
    with typed_errors(str(p)):
        try:
            archive = TorchArchive(p, limits)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, ValueError) as exc:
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
        with archive:
            return _read_archive(archive, limits)


def _read_archive(archive: TorchArchive, limits: LoadLimits) -> Any:
    p = archive.where
    names = archive.names()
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
    member_names = set(names)
    if order in member_names and bytes(archive.read(order)).strip() not in {b"little", b""}:
        raise CheckpointError(
            f"{p}: big-endian checkpoints are not supported",
            failure=CheckpointFailure.UNSUPPORTED,
        )

    def read_record(key: str) -> bytearray:
        member = f"{prefix}data/{key}"
        if member not in member_names:
            raise _corrupt(f"{p}: corrupt checkpoint, storage record {member} missing")
        return archive.read(member)

    info = archive.zf.getinfo(pkls[0])
    if info.file_size > limits.max_pickle_bytes:
        raise limit_error(
            p, "the pickle size", "max_pickle_bytes", info.file_size, limits.max_pickle_bytes,
            _PICKLE,
        )  # fmt: skip
    return unpickle_bytes(archive.read(pkls[0]), read_record, where=p, limits=limits)


def unpickle_bytes(
    data: bytes | bytearray,
    read_record: Callable[[str], bytes | bytearray],
    *,
    where: str = "<bytes>",
    limits: LoadLimits = DEFAULT_LIMITS,
) -> Any:
    """Unpickle ``data`` with :class:`RestrictedUnpickler`; any failure becomes a CheckpointError.

    The stream is first checked by :func:`scan_pickle`.

    Args:
        data: The pickle stream (a torch archive's ``data.pkl``).
        read_record: ``key -> bytes`` of the archive's storage records.
        where: Name used in error messages.
        limits: Bounds on the pickle and the tensors (see :class:`LoadLimits`).

    Raises:
        UnsafeCheckpointError: For a global outside the allow-list.
        CheckpointError: For a corrupt stream, or one over a limit.
    """
    with typed_errors(where):
        scan_pickle(data, where=where, limits=limits)
        try:
            return RestrictedUnpickler(
                io.BytesIO(data), read_record, limits=limits, where=where
            ).load()
        except CheckpointError:
            raise
        except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError,
                LookupError, RuntimeError, ArithmeticError) as exc:  # fmt: skip
            raise CheckpointError(
                f"{where}: corrupt checkpoint ({type(exc).__name__}: {str(exc)[:200]})",
                failure=CheckpointFailure.CORRUPT,
            ) from exc
