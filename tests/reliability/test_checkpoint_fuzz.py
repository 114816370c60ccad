"""Hostile checkpoints: every crafted or mutated file is refused with a typed error, in bounded
time and memory, or loads.

The files run in a child process (:func:`run_cases`) whose address space is capped with
``RLIMIT_AS`` at what it uses after a warm-up load plus 512 MiB, so the memory bound is enforced
by the kernel, not taken on trust: an allocation beyond it fails there (and is reported as a
``memory`` outcome, whatever the loader turned it into). Per file the child reports the outcome,
the error type and ``failure``, the wall and CPU time and the peak resident memory above the
level before the file (``VmHWM``, reset per file through ``/proc/self/clear_refs``). A file that
kills the child (a segfault) is reported as ``crashed`` and the rest run in a fresh child.

Bounds asserted per file: outcome ``ok`` or ``refused`` (a ``SpotlightError``), CPU time
<= 1 s (wall time <= 3 s: the machines here are shared), peak memory <= 512 MiB.
"""

from __future__ import annotations

import collections
import contextlib
import json
import os
import pickle
import random
import struct
import subprocess
import sys
import tempfile
import types
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import spotlight
from spotlight.errors import CheckpointFailure as F

CAP_MB = 512
MAX_CPU_S = 1.0
MAX_WALL_S = 3.0

# ------------------------------------------------------------------------------------------------
# the child process
# ------------------------------------------------------------------------------------------------
_CHILD = r"""
import json, os, re, resource, sys, time

def vm_bytes():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")

def status_kib(field):
    with open("/proc/self/status") as fh:
        m = re.search(field + r":\s+(\d+)", fh.read())
    return int(m.group(1)) if m else 0

def main():
    cases = json.loads(open(sys.argv[1]).read())
    warm, cap_mb = sys.argv[2:4]
    import torch
    torch.set_num_threads(1)
    from spotlight.detect import load_checkpoint
    from spotlight.errors import SpotlightError
    for w in filter(None, warm.split(os.pathsep)):
        load_checkpoint(w)  # lazy initialisation (meta kernels, allocator pools) is not timed
    cap = vm_bytes() + int(cap_mb) * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    for path in cases:
        print("START " + path, flush=True)
        try:
            with open("/proc/self/clear_refs", "w") as fh:
                fh.write("5")
        except OSError:
            pass
        base = status_kib("VmRSS")
        t0, c0 = time.perf_counter(), time.process_time()
        outcome, err, failure = "ok", None, None
        try:
            load_checkpoint(path)
        except SpotlightError as exc:
            outcome, err = "refused", type(exc).__name__
            failure = getattr(getattr(exc, "failure", None), "value", None)
            cause, seen = exc, 0
            while cause is not None and seen < 50:
                if isinstance(cause, MemoryError):
                    outcome = "memory"
                cause, seen = cause.__cause__ or cause.__context__, seen + 1
            msg = str(exc)[:300]
        except MemoryError:
            outcome, err, msg = "memory", "MemoryError", ""
        except BaseException as exc:
            outcome, err, msg = "escaped", type(exc).__name__, str(exc)[:300]
        else:
            msg = ""
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        peak_mb = max(status_kib("VmHWM") - base, 0) / 1024
        print("RESULT " + json.dumps({"path": path, "outcome": outcome, "error": err,
              "failure": failure, "message": msg, "wall_s": wall, "cpu_s": cpu,
              "peak_mb": peak_mb}), flush=True)

main()
"""


def run_cases(
    paths: list[Path], warm: list[Path], *, cap_mb: int = CAP_MB, timeout_s: float = 240
) -> dict[str, dict[str, Any]]:
    """Load each file in a child process under ``RLIMIT_AS``; ``path -> result`` (see the module
    docstring). A crash is recorded against the file being loaded and the rest run again."""
    env = dict(os.environ)
    src = str(Path(spotlight.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    results: dict[str, dict[str, Any]] = {}
    remaining = [str(p) for p in paths]
    with tempfile.TemporaryDirectory() as tmp:
        while remaining:
            listing = Path(tmp) / "cases.json"
            listing.write_text(json.dumps(remaining))
            proc = subprocess.run(
                [sys.executable, "-c", _CHILD, str(listing), os.pathsep.join(map(str, warm)),
                 str(cap_mb)],
                capture_output=True, text=True, timeout=timeout_s, env=env, check=False,
            )  # fmt: skip
            started = None
            for line in proc.stdout.splitlines():
                if line.startswith("START "):
                    started = line[6:]
                elif line.startswith("RESULT "):
                    r = json.loads(line[7:])
                    results[r["path"]] = r
                    started = None
            if started is not None:
                results[started] = {
                    "path": started, "outcome": "crashed", "error": f"exit {proc.returncode}",
                    "failure": None, "message": proc.stderr[-500:], "wall_s": 0.0, "cpu_s": 0.0,
                    "peak_mb": 0.0,
                }  # fmt: skip
            elif proc.returncode != 0:
                raise AssertionError(f"the child failed outside a case:\n{proc.stderr[-3000:]}")
            remaining = [p for p in remaining if p not in results]
    return results


def check_bounds(r: dict[str, Any]) -> None:
    name = Path(r["path"]).name
    assert r["outcome"] in ("ok", "refused"), f"{name}: {r}"
    assert r["cpu_s"] <= MAX_CPU_S, f"{name}: {r['cpu_s']:.2f} s CPU"
    assert r["wall_s"] <= MAX_WALL_S, f"{name}: {r['wall_s']:.2f} s wall"
    assert r["peak_mb"] <= CAP_MB, f"{name}: {r['peak_mb']:.0f} MB peak"


def summary(results: dict[str, dict[str, Any]], title: str) -> str:
    rs = list(results.values())
    worst_t = max(rs, key=lambda r: r["wall_s"])
    worst_c = max(rs, key=lambda r: r["cpu_s"])
    worst_m = max(rs, key=lambda r: r["peak_mb"])
    outcomes = collections.Counter(r["outcome"] for r in rs)
    failures = collections.Counter(r["failure"] or "-" for r in rs)
    return (
        f"{title}: {len(rs)} files {dict(outcomes)} {dict(failures)}; "
        f"max wall {worst_t['wall_s']:.3f} s ({worst_t.get('name', worst_t['path'])}), "
        f"max cpu {worst_c['cpu_s']:.3f} s ({worst_c.get('name', worst_c['path'])}), "
        f"max peak {worst_m['peak_mb']:.1f} MB ({worst_m.get('name', worst_m['path'])})"
    )


# ------------------------------------------------------------------------------------------------
# pickle and archive crafting
# ------------------------------------------------------------------------------------------------
P2, STOP, MARK, TUPLE, REDUCE = b"\x80\x02", b".", b"(", b"t", b"R"


def G(module: str, name: str) -> bytes:
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def V(x: Any) -> bytes:
    """The opcodes of a plain value (no PROTO/STOP; strings and tuples get memo slots 0, 1 …)."""
    return pickle.dumps(x, protocol=2)[2:-1]


def S(text: str) -> bytes:
    """A string with no memo slot (BINUNICODE)."""
    b = text.encode()
    return b"X" + struct.pack("<I", len(b)) + b


def Tup(*items: bytes) -> bytes:
    """A tuple with no memo slot."""
    return MARK + b"".join(items) + TUPLE


def ints(values: Any) -> bytes:
    return values if isinstance(values, bytes) else Tup(*(V(int(v)) for v in values))


def call(fn: bytes, *args: bytes) -> bytes:
    return fn + MARK + b"".join(args) + TUPLE + REDUCE


def storage(key: str, numel: int, dtype: str = "FloatStorage") -> bytes:
    return Tup(S("storage"), G("torch", dtype), S(key), S("cpu"), V(numel)) + b"Q"


def tensor(st: bytes, offset: int, size: Any, stride: Any) -> bytes:
    return call(
        G("torch._utils", "_rebuild_tensor_v2"), st, V(offset), ints(size), ints(stride),
        V(False), call(G("collections", "OrderedDict")),
    )  # fmt: skip


def prog(*ops: bytes) -> bytes:
    return P2 + b"".join(ops) + STOP


def write_pt(
    path: Path,
    pkl: bytes,
    records: dict[str, bytes] | None = None,
    *,
    compress: int = zipfile.ZIP_STORED,
) -> Path:
    with zipfile.ZipFile(path, "w", compress) as zf:
        zf.writestr("archive/data.pkl", pkl)
        zf.writestr("archive/byteorder", "little")
        for k, v in (records or {}).items():
            zf.writestr(f"archive/data/{k}", v)
    return path


def central_entries(data: bytes) -> list[int]:
    """Offsets of the zip central-directory entries."""
    out, i = [], data.find(b"PK\x01\x02")
    while i >= 0:
        out.append(i)
        n, m, k = struct.unpack_from("<HHH", data, i + 28)
        i = data.find(b"PK\x01\x02", i + 46 + n + m + k)
    return out


def patch_central(path: Path, member: str | dict[str, dict[str, int]], **fields: int) -> Path:
    """Overwrite central-directory fields (crc, csize, size, flags, method, offset) of a member
    (or of several: ``{member: {field: value}}``), in one pass over the file."""
    edits = member if isinstance(member, dict) else {member: fields}
    data = bytearray(path.read_bytes())
    layout = {"flags": (8, "<H"), "method": (10, "<H"), "crc": (16, "<I"), "csize": (20, "<I"),
              "size": (24, "<I"), "offset": (42, "<I")}  # fmt: skip
    for i in central_entries(bytes(data)):
        n = struct.unpack_from("<H", data, i + 28)[0]
        name = data[i + 46 : i + 46 + n].decode()
        if name in edits:
            for key, value in edits[name].items():
                off, fmt = layout[key]
                struct.pack_into(fmt, data, i + off, value)
    path.write_bytes(bytes(data))
    return path


@contextlib.contextmanager
def fake_ultralytics() -> Iterator[dict[str, type]]:
    """Importable stand-ins for the ultralytics classes, so the stdlib pickler can name them."""
    names = {"ultralytics.nn.tasks": ["DetectionModel"], "ultralytics.nn.modules.head": ["Detect"],
             "ultralytics.nn.modules.block": ["Seq", "C2f"]}  # fmt: skip
    added, classes = [], {}
    for mod in ["ultralytics", "ultralytics.nn", "ultralytics.nn.modules", *names]:
        if mod not in sys.modules:
            sys.modules[mod] = types.ModuleType(mod)
            added.append(mod)
        for cls_name in names.get(mod, []):
            cls = type(cls_name, (), {"__module__": mod, "__qualname__": cls_name})
            setattr(sys.modules[mod], cls_name, cls)
            classes[cls_name] = cls
    try:
        yield classes
    finally:
        for mod in added:
            del sys.modules[mod]


def obj(cls: type, **state: Any) -> Any:
    o = cls.__new__(cls)
    o.__dict__.update(state)
    return o


def fake_model_pt(
    path: Path,
    *,
    yaml: dict[str, Any] | None = None,
    nc: Any = 1,
    reg_max: Any = 16,
    names: Any = None,
) -> Path:
    """An ultralytics-shaped checkpoint with no weights: a DetectionModel + Detect head + yaml."""
    with fake_ultralytics() as c:
        head = obj(c["Detect"], nc=nc, reg_max=reg_max, _modules={}, _parameters={}, _buffers={})
        seq = obj(c["Seq"], _modules={"0": head}, _parameters={}, _buffers={})
        y = {"nc": 1, "scales": {"n": [0.33, 0.25, 1024]}, "scale": "n", "backbone": [], "head": []}
        y.update(yaml or {})
        model = obj(c["DetectionModel"], yaml=y, _modules={"model": seq}, _parameters={},
                    _buffers={}, names=names if names is not None else {0: "a"})  # fmt: skip
        pkl = pickle.dumps({"model": model, "train_args": {"task": "detect"}}, protocol=2)
    return write_pt(path, pkl)


def module_dag(levels: int, fanout: int) -> bytes:
    """A module tree that shares each level ``fanout`` times: fanout**levels paths, tiny pickle."""
    block = G("ultralytics.nn.modules.block", "C2f") + b")\x81"

    def put(i: int) -> bytes:
        return b"r" + struct.pack("<I", i)

    def get(i: int) -> bytes:
        return b"j" + struct.pack("<I", i)

    ops = [P2, block + b"}" + S("_modules") + b"}" + b"sb" + put(0)]
    for lvl in range(1, levels + 1):
        kids = b"".join(S(f"k{j}") + get(lvl - 1) for j in range(fanout))
        ops.append(block + b"}" + S("_modules") + b"}" + MARK + kids + b"usb" + put(lvl))
    head = G("ultralytics.nn.modules.head", "Detect") + b")\x81}b"
    seq = (G("ultralytics.nn.modules.block", "Seq") + b")\x81}" + S("_modules") + b"}" + MARK
           + S("0") + get(levels) + S("1") + head + b"usb")  # fmt: skip
    model = (G("ultralytics.nn.tasks", "DetectionModel") + b")\x81}" + S("_modules") + b"}"
             + S("model") + seq + b"ssb")  # fmt: skip
    return b"".join(ops) + model + STOP


# ------------------------------------------------------------------------------------------------
# the crafted attacks: name -> (builder, expected failures)
# ------------------------------------------------------------------------------------------------
Builder = Callable[[Path, Path, Path], Path]  # (out dir, real .pt, small real .safetensors)
CASES: dict[str, tuple[Builder, set[F]]] = {}


def case(name: str, *expected: F) -> Callable[[Builder], Builder]:
    def deco(fn: Builder) -> Builder:
        CASES[name] = (fn, set(expected))
        return fn

    return deco


def _flt(n: int) -> bytes:
    return bytes(4 * n)


# -- zip archives --------------------------------------------------------------------------------
@case("zip/deflate-bomb-storage", F.ARCHIVE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(tensor(storage("0", 16 << 20), 0, (16 << 20,), (1,)))
    return write_pt(d / "a.pt", pkl, {"0": bytes(64 << 20)}, compress=zipfile.ZIP_DEFLATED)


@case("zip/deflate-bomb-pickle", F.ARCHIVE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", P2 + b"N0" * (16 << 20) + b"N.", compress=zipfile.ZIP_DEFLATED)


@case("zip/declares-more-than-stored", F.CORRUPT, F.ARCHIVE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    p = write_pt(d / "a.pt", prog(tensor(storage("0", 4), 0, (4,), (1,))), {"0": _flt(4)})
    return patch_central(p, "archive/data/0", size=0xFFFFFFF0)


@case("zip/declares-4gib-deflated", F.ARCHIVE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    p = write_pt(d / "a.pt", prog(tensor(storage("0", 4), 0, (4,), (1,))), {"0": _flt(4)},
                 compress=zipfile.ZIP_DEFLATED)  # fmt: skip
    return patch_central(p, "archive/data/0", size=0xFFFFFFF0)


@case("zip/inflates-past-declared-size", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    p = write_pt(d / "a.pt", prog(tensor(storage("0", 250), 0, (250,), (1,))),
                 {"0": bytes(64 << 20)}, compress=zipfile.ZIP_DEFLATED)  # fmt: skip
    return patch_central(p, "archive/data/0", size=1000)


@case("zip/overlapping-members", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    recs = {str(i): _flt(1 << 16) for i in range(200)}
    pkl = prog(b"]" + MARK + b"".join(tensor(storage(str(i), 1 << 16), 0, (1 << 16,), (1,))
                                     for i in range(200)) + b"e")  # fmt: skip
    p = write_pt(d / "a.pt", pkl, recs)
    with zipfile.ZipFile(p) as zf:
        first = zf.getinfo("archive/data/0").header_offset
    return patch_central(p, {f"archive/data/{i}": {"offset": first} for i in range(1, 200)})


@case("zip/too-many-members", F.ARCHIVE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    p = d / "a.pt"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("archive/data.pkl", prog(V(None)))
        for i in range(65_537):
            zf.writestr(f"archive/data/{i}", b"")
    return p


@case("zip/encrypted-member", F.UNSUPPORTED)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return patch_central(write_pt(d / "a.pt", prog(V(None))), "archive/data.pkl", flags=1)


@case("zip/bzip2-member", F.UNSUPPORTED)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(V(None)), compress=zipfile.ZIP_BZIP2)


@case("zip/member-beyond-the-file", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    p = write_pt(d / "a.pt", prog(tensor(storage("0", 4), 0, (4,), (1,))), {"0": _flt(4)})
    return patch_central(p, "archive/data/0", offset=10**9)


@case("zip/truncated-real", F.FORMAT, F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    p = d / "a.pt"
    p.write_bytes(pt.read_bytes()[: 3 << 20])
    return p


# -- allow-listed callables as amplifiers ------------------------------------------------------
_RANGE = call(G("builtins", "range"), V(10**10))


@case("pickle/frozenset-of-range", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("builtins", "frozenset"), _RANGE)))


@case("pickle/set-of-range", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("__builtin__", "set"), _RANGE)))


@case("pickle/bytearray-of-size", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("builtins", "bytearray"), V(10**10))))


@case("pickle/bytearray-of-range", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("builtins", "bytearray"), _RANGE)))


@case("pickle/torch-size-of-range", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("torch", "Size"), _RANGE)))


@case("pickle/ordered-dict-of-range", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("collections", "OrderedDict"), _RANGE)))


@case("pickle/frozenset-of-storage", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(call(G("builtins", "frozenset"), storage("0", 1 << 20)))
    return write_pt(d / "a.pt", pkl, {"0": _flt(1 << 20)})


@case("pickle/bytearray-of-storage", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(call(G("builtins", "bytearray"), storage("0", 1 << 20)))
    return write_pt(d / "a.pt", pkl, {"0": _flt(1 << 20)})


@case("pickle/bytearray-of-2mib-bytes", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("builtins", "bytearray"), V(bytes(2 << 20)))))


@case("pickle/frozenset-of-2m-char-string", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("builtins", "frozenset"), S("ab" * (1 << 20)))))


@case("pickle/frozenset-of-long-list", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    items = b"]" + b"".join(MARK + b"K\x00" * 1000 + b"e" for _ in range(1100))
    return write_pt(d / "a.pt", prog(G("builtins", "frozenset") + items + b"\x85" + REDUCE))


@case("pickle/names-100001", F.MODEL_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return fake_model_pt(d / "a.pt", names=["x"] * 100_001)


# -- the pickle machine itself -----------------------------------------------------------------
@case("pickle/memo-index-4g", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", P2 + b"N" + b"r" + struct.pack("<I", 0xFFFFFFF0) + STOP)


@case("pickle/memo-index-text-put", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", b"N" + b"p99999999999\n" + STOP)


@case("pickle/deep-tuple-dict-key", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:  # hashing it would overflow the C stack (segfault)
    return write_pt(d / "a.pt", P2 + b"}" + b")" + b"\x85" * 300_000 + b"K\x01s" + STOP)


@case("pickle/deep-frozenset-of-tuple", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    deep = b")" + b"\x85" * 300_000
    return write_pt(d / "a.pt", prog(G("builtins", "frozenset") + deep + b"\x85\x85" + REDUCE))


@case("pickle/deep-list", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", P2 + b"]" * 200_000 + b"a" * 199_999 + STOP)


@case("pickle/deep-list-by-mutation", F.FORMAT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    # The scan's depth is exact for tuples (what hashing recurses into); a list deepened later
    # through the memo is harmless: every consumer that recurses (repr, ==, json) is guarded.
    n = 20_000
    ops = b"".join(b"]r" + struct.pack("<I", i) + b"0" for i in range(n))
    links = b"".join(b"j" + struct.pack("<I", i) + b"j" + struct.pack("<I", i + 1) + b"a0"
                     for i in range(n - 1))  # fmt: skip
    return write_pt(d / "a.pt", P2 + ops + links + b"j" + struct.pack("<I", 0) + STOP)


@case("pickle/too-many-opcodes", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", P2 + b"}0" * 1_100_000 + b"N" + STOP)


@case("pickle/empty-sets-flood", F.PICKLE_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:  # protocol 4 EMPTY_SET: 1 byte -> 216 bytes each
    return write_pt(d / "a.pt", b"\x80\x04" + b"(" + b"\x8f" * 2_500_000 + b"l" + STOP)


@case("pickle/binunicode8-2^62", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", b"\x80\x04\x8d" + struct.pack("<Q", 1 << 62) + b"abc" + STOP)


@case("pickle/frame-2^62", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", b"\x80\x04\x95" + struct.pack("<Q", 1 << 62) + b"N" + STOP)


@case("pickle/long4-2gib", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", P2 + b"\x8b" + struct.pack("<i", 2**31 - 1) + b"\x01" + STOP)


@case("pickle/bare-pickle-truncated", F.FORMAT, F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", P2 + b"(" * 100)


@case("pickle/module-dag-4^8", F.MODEL_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", module_dag(8, 4))


# -- refused globals that would allocate or resize ---------------------------------------------
for _mod, _name in [
    ("torch._utils", "_rebuild_tensor"),  # v1: storage.set_(...) with any size
    ("torch", "Tensor"),  # Tensor.set_ / resize_ through __reduce__
    ("torch._utils", "_rebuild_wrapper_subclass"),
    ("torch", "empty"),
    ("torch", "ones"),
    ("numpy", "zeros"),
    ("builtins", "list"),
    ("builtins", "getattr"),
]:

    def _build(d: Path, pt: Path, sf: Path, _m: str = _mod, _n: str = _name) -> Path:
        return write_pt(d / "a.pt", prog(call(G(_m, _n), V(10**6), V(10**6))))

    CASES[f"global/{_mod}.{_name}"] = (_build, {F.UNSAFE_GLOBAL})


# -- tensors -----------------------------------------------------------------------------------
@case("tensor/zero-stride-10^10", F.TENSOR_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(tensor(storage("0", 1), 0, (100_000, 100_000), (0, 0)))
    return write_pt(d / "a.pt", pkl, {"0": _flt(1)})


@case("tensor/overlapping-stride", F.TENSOR_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(tensor(storage("0", 1 << 16), 0, (1 << 15, 1 << 15), (1, 1)))
    return write_pt(d / "a.pt", pkl, {"0": _flt(1 << 16)})


@case("tensor/shared-views-x200", F.TENSOR_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    st_ops = storage("0", 1 << 20) + b"r" + struct.pack("<I", 0)
    views = b"".join(tensor(b"j" + struct.pack("<I", 0), 0, (1 << 20,), (1,)) for _ in range(200))
    pkl = prog(st_ops + b"0" + b"]" + MARK + views + b"e")
    return write_pt(d / "a.pt", pkl, {"0": _flt(1 << 20)})


@case("tensor/beyond-storage", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(tensor(storage("0", 10), 5, (1000,), (1,))), {"0": _flt(10)})


@case("tensor/storage-claims-10^12", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(tensor(storage("0", 10**12), 0, (4,), (1,))), {"0": _flt(4)})


@case("tensor/100-dims", F.TENSOR_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(tensor(storage("0", 1), 0, (1,) * 100, (1,) * 100))
    return write_pt(d / "a.pt", pkl, {"0": _flt(1)})


@case("tensor/torch-size-100-dims", F.TENSOR_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(call(G("torch", "Size"), V((1,) * 100))))


@case("tensor/size-is-range", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    pkl = prog(call(G("torch._utils", "_rebuild_tensor_v2"), storage("0", 1), V(0), _RANGE,
                    V((1,)), V(False), call(G("collections", "OrderedDict"))))  # fmt: skip
    return write_pt(d / "a.pt", pkl, {"0": _flt(1)})


@case("tensor/negative-stride", F.CORRUPT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return write_pt(d / "a.pt", prog(tensor(storage("0", 4), 3, (4,), (-1,))), {"0": _flt(4)})


# -- model size from pickled metadata (ultralytics yaml) ---------------------------------------
def _yaml_case(name: str, yaml: dict[str, Any], *expected: F, **kw: Any) -> None:
    def build(d: Path, pt: Path, sf: Path) -> Path:
        return fake_model_pt(d / "a.pt", yaml=yaml, **kw)

    CASES[f"yaml/{name}"] = (build, set(expected))


_yaml_case("depth-1e6", {"scales": {"n": [1e6, 0.25, 1024]}}, F.MODEL_LIMIT)
_yaml_case("width-1e6", {"scales": {"n": [0.33, 1e6, 1024]}}, F.MODEL_LIMIT)
_yaml_case("max-channels-1e12", {"scales": {"n": [0.33, 0.25, 10**12]}}, F.MODEL_LIMIT)
_yaml_case("scale-not-numeric", {"scales": {"n": ["abc", 0.25, 1024]}}, F.METADATA)
_yaml_case("scale-inf", {"scales": {"n": [float("inf"), 0.25, 1024]}}, F.METADATA)
_yaml_case("scale-10^400", {"scales": {"n": [10**400, 0.25, 1024]}}, F.METADATA)
_yaml_case("scale-unknown-key", {"scale": "zz"}, F.UNSUPPORTED)
_yaml_case("scale-unhashable", {"scale": ["n"]}, F.UNSUPPORTED)
_yaml_case("depth-string-1e999", {"scales": None, "depth_multiple": "1e999"}, F.METADATA)
_yaml_case(
    "layers-10k",
    {"backbone": [[-1, 1, "Conv", [16, 3, 2]]] * 10_000, "head": [[-1, 1, "Detect", ["nc"]]]},
    F.MODEL_LIMIT,
)
_yaml_case(
    "repeats-10^15",
    {"backbone": [[-1, 10**15, "C2f", [16]]], "head": [[-1, 1, "Detect", ["nc"]]]},
    F.MODEL_LIMIT,
)
_yaml_case(
    "channels-10^6",
    {"scales": {"n": [1.0, 1.0, 8192]},
     "backbone": [[-1, 1, "Conv", [10**6, 3, 2]], [-1, 1, "Conv", [10**6, 3, 2]]],
     "head": [[[-1], 1, "Detect", ["nc"]]]},
    F.MODEL_LIMIT,
)  # fmt: skip
_yaml_case(
    "module-os-system",
    {"backbone": [[-1, 1, "os.system", ["touch /tmp/x"]]], "head": [[-1, 1, "Detect", ["nc"]]]},
    F.UNSUPPORTED,
)
_yaml_case(
    "arg-string-100k",
    {"backbone": [[-1, 1, "Conv", ["(" * 100_000]]], "head": [[-1, 1, "Detect", ["nc"]]]},
    F.METADATA_LIMIT,
)
_yaml_case(
    "arg-nested-parens",
    {"backbone": [[-1, 1, "Conv", ["(" * 100 + ")" * 100]]], "head": [[-1, 1, "Detect", ["nc"]]]},
    F.UNSUPPORTED,
    F.METADATA,
)
_yaml_case(
    "kernel-10^18",
    {"backbone": [[-1, 1, "Conv", [16, 10**18, 1]]], "head": [[-1, 1, "Detect", ["nc"]]]},
    F.MODEL_LIMIT,
    F.UNSUPPORTED,
)
_yaml_case(
    "from-out-of-range",
    {"backbone": [[999, 1, "Conv", [16, 3, 2]]], "head": [[-1, 1, "Detect", ["nc"]]]},
    F.UNSUPPORTED,
)
_yaml_case(
    "upsample-factor-0",
    {"backbone": [[-1, 1, "Conv", [16, 3, 2]], [-1, 1, "nn.Upsample", [None, 0, "nearest"]]],
     "head": [[-1, 1, "Detect", ["nc"]]]},
    F.UNSUPPORTED,
    F.MISMATCH,
)  # fmt: skip
_yaml_case("nc-10^9", {}, F.MODEL_LIMIT, nc=10**9)
_yaml_case("nc-string", {}, F.METADATA, nc="1")
_yaml_case("reg-max-10^6", {}, F.MODEL_LIMIT, reg_max=10**6)
_yaml_case("activation-other", {"activation": "os.system('x')"}, F.UNSUPPORTED)


def _patched_real(old: bytes, new: bytes, after: bytes = b"scales") -> Builder:
    def build(d: Path, pt: Path, sf: Path) -> Path:
        dst = d / "a.pt"
        with zipfile.ZipFile(pt) as zin, zipfile.ZipFile(dst, "w") as zout:
            for info in zin.infolist():
                data = zin.read(info.filename)
                if info.filename.endswith("/data.pkl"):
                    at = data.index(old, data.index(after))
                    data = data[:at] + new + data[at + len(old) :]
                zout.writestr(info.filename, data)
        return dst

    return build


_G = struct.Struct(">d")
CASES["real/scales-n-depth-1e6"] = (
    _patched_real(b"G" + _G.pack(0.33), b"G" + _G.pack(1e6)), {F.MODEL_LIMIT})  # fmt: skip
CASES["real/scales-n-width-1e6"] = (
    _patched_real(b"G" + _G.pack(0.25), b"G" + _G.pack(1e6)), {F.MODEL_LIMIT})  # fmt: skip
CASES["real/scales-n-depth-nan"] = (
    _patched_real(b"G" + _G.pack(0.33), b"G" + _G.pack(float("nan"))), {F.METADATA})  # fmt: skip
CASES["real/scales-n-channels-65535"] = (
    _patched_real(b"M\x00\x04", b"M\xff\xff"), {F.MODEL_LIMIT})  # fmt: skip
CASES["real/claims-x-holds-n"] = (
    _patched_real(b"G" + _G.pack(0.33) + b"G" + _G.pack(0.25) + b"M\x00\x04",
                  b"G" + _G.pack(1.0) + b"G" + _G.pack(1.25) + b"M\x00\x02"), {F.MISMATCH})  # fmt: skip


# -- safetensors -------------------------------------------------------------------------------
def _st_tensors(sf: Path) -> dict[str, Any]:
    from safetensors.torch import load_file

    return load_file(str(sf))


def _st_meta(sf: Path) -> dict[str, Any]:
    from safetensors import safe_open

    with safe_open(str(sf), framework="pt") as f:
        meta: dict[str, Any] = json.loads(f.metadata()["spotlight"])
    return meta


def write_st(path: Path, sf: Path, text: str | None = None, **changes: Any) -> Path:
    """The small real safetensors with its metadata replaced (``text``) or updated."""
    from safetensors.torch import save_file

    if text is None:
        meta = _st_meta(sf)
        for key, value in changes.items():
            target = meta
            *parents, leaf = key.split(".")
            for k in parents:
                target = target[k]
            target[leaf] = value
        text = json.dumps(meta)
    save_file(_st_tensors(sf), str(path), metadata={"spotlight": text})
    return path


def raw_st(path: Path, header: bytes, n: int | None = None, tail: bytes = b"") -> Path:
    path.write_bytes(struct.pack("<Q", len(header) if n is None else n) + header + tail)
    return path


def _st_case(name: str, *expected: F, text: str | None = None, **changes: Any) -> None:
    def build(d: Path, pt: Path, sf: Path) -> Path:
        return write_st(d / "a.safetensors", sf, text, **changes)

    CASES[f"safetensors/{name}"] = (build, set(expected))


_HEAD = '{"format": "spotlight-yolov8", "format_version": 1, "x": '
_st_case("json-depth-100k", F.METADATA_LIMIT, text=_HEAD + "[" * 100_000 + "]" * 100_000 + "}")
_st_case("json-5mib", F.METADATA_LIMIT, text=_HEAD + json.dumps("a" * (5 << 20)) + "}")
_st_case("json-invalid", F.METADATA, text=_HEAD + "}}")
_st_case("json-nan", F.METADATA, text=_HEAD + "NaN}")
_st_case("json-int-5000-digits", F.METADATA, text=_HEAD + "1" * 5000 + "}")
_st_case("version-string", F.METADATA, format_version="abc")
_st_case(
    "version-1e999",
    F.METADATA,
    text=_HEAD.replace('"format_version": 1', '"format_version": 1e999') + "1}",
)
_st_case("version-10^30", F.METADATA, format_version=10**30)
_st_case("version-negative", F.METADATA, format_version=-1)
_st_case("version-bool", F.METADATA, format_version=True)
_st_case("version-list", F.METADATA, format_version=[1])
_st_case("task-dict", F.METADATA, task={"a": 1})
_st_case("names-not-list", F.METADATA, names="abc")
_st_case("names-200k", F.MODEL_LIMIT, names=["a"] * 200_000)
_st_case("names-ints", F.METADATA, names=[1])
_st_case("fused-string", F.METADATA, fused="yes")
_st_case("imgsz-float", F.METADATA, imgsz=1.5)
_st_case("model-not-dict", F.METADATA, model=[1, 2])
_st_case("model-nc-10^12", F.MODEL_LIMIT, **{"model.nc": 10**12})
_st_case("model-nc-string", F.METADATA, **{"model.nc": "1"})
_st_case("model-nc-negative", F.METADATA, **{"model.nc": -1})
_st_case("model-depth-1e308", F.MODEL_LIMIT, **{"model.depth": 1e308})
_st_case("model-depth-string", F.METADATA, **{"model.depth": "0.33"})
_st_case("model-width-1e6", F.MODEL_LIMIT, **{"model.width": 1e6})
_st_case("model-max-channels-10^30", F.MODEL_LIMIT, **{"model.max_channels": 10**30})
_st_case("model-reg-max-10^9", F.MODEL_LIMIT, **{"model.reg_max": 10**9})
_st_case("model-scale-odd", F.METADATA, **{"model.scale": "x; rm -rf /"})
_st_case("model-scale-int", F.METADATA, **{"model.scale": 5})
_st_case("model-scale-x-holds-tiny", F.MISMATCH,
         **{"model.scale": "x", "model.depth": 1.0, "model.width": 1.25, "model.max_channels": 512})  # fmt: skip
_st_case(
    "model-backbone-10k",
    F.MODEL_LIMIT,
    **{"model.backbone": [[-1, 1, "Conv", [16, 3, 2]]] * 10_000},
)
_st_case("model-backbone-string", F.METADATA, **{"model.backbone": "Conv"})
_st_case("model-backbone-module-eval", F.UNSUPPORTED,
         **{"model.backbone": [[-1, 1, "__import__('os').system", []]]})  # fmt: skip
_st_case(
    "model-backbone-repeats-10^15", F.MODEL_LIMIT, **{"model.backbone": [[-1, 10**15, "C2f", [16]]]}
)
_st_case(
    "model-backbone-arg-100k",
    F.METADATA_LIMIT,
    **{"model.backbone": [[-1, 1, "Conv", ["9" * 100_000]]]},
)
_st_case("model-backbone-arg-dict", F.METADATA, **{"model.backbone": [[-1, 1, "Conv", [{"a": 1}]]]})
_st_case("model-backbone-channels-10^6", F.MODEL_LIMIT,
         **{"model.width": 1.0, "model.max_channels": 8192,
            "model.backbone": [[-1, 1, "Conv", [10**6, 3, 2]], [-1, 1, "Conv", [10**6, 3, 2]]],
            "model.head": [[-1, 1, "Detect", ["nc"]]]})  # fmt: skip
_st_case("model-backbone-negative-channels", F.UNSUPPORTED, F.MISMATCH,
         **{"model.backbone": [[-1, 1, "Conv", [-16, 3, 2]]]})  # fmt: skip
_st_case("model-head-from-999", F.UNSUPPORTED, **{"model.head": [[999, 1, "Detect", ["nc"]]]})


@case("safetensors/header-2^63", F.METADATA_LIMIT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return raw_st(d / "a.safetensors", b"{}", n=2**63 - 1)


@case("safetensors/header-15mib-claimed", F.FORMAT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return raw_st(d / "a.safetensors", b"{}", n=15 << 20)


@case("safetensors/tensor-10^12-elements", F.FORMAT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    h = {"w": {"dtype": "F32", "shape": [10**6, 10**6], "data_offsets": [0, 4]}}
    return raw_st(d / "a.safetensors", json.dumps(h).encode(), tail=bytes(4))


@case("safetensors/offsets-beyond-file", F.FORMAT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    h = {"w": {"dtype": "F32", "shape": [1 << 28], "data_offsets": [0, 1 << 30]}}
    return raw_st(d / "a.safetensors", json.dumps(h).encode(), tail=bytes(4))


@case("safetensors/header-deep-json", F.FORMAT)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return raw_st(
        d / "a.safetensors", b'{"__metadata__": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    )


@case("safetensors/metadata-not-string", F.FORMAT, F.METADATA)
def _(d: Path, pt: Path, sf: Path) -> Path:
    return raw_st(d / "a.safetensors", b'{"__metadata__": {"spotlight": 5}}')


def _sidecar(name: str, payload: bytes, *expected: F) -> None:
    def build(d: Path, pt: Path, sf: Path) -> Path:
        from safetensors.torch import save_file

        p = d / "a.safetensors"
        save_file(_st_tensors(sf), str(p))  # no header metadata: the sidecar is read
        p.with_suffix(".json").write_bytes(payload)
        return p

    CASES[f"sidecar/{name}"] = (build, set(expected))


_sidecar("invalid-utf8", b'{"format": "\xff\xfe"}', F.METADATA)
_sidecar("utf16", '{"format": "spotlight-yolov8"}'.encode("utf-16"), F.METADATA)
_sidecar("deep", b"[" * 100_000 + b"]" * 100_000, F.METADATA_LIMIT)
_sidecar("5mib", b'"' + b"a" * (5 << 20) + b'"', F.METADATA_LIMIT)


# ------------------------------------------------------------------------------------------------
# fixtures
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def real_pt(ultralytics_fixtures: Path) -> Path:
    return ultralytics_fixtures / "yolov8n_nc1.pt"


@pytest.fixture(scope="module")
def small_st(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small real checkpoint written by the library (a YOLOv8 at width 1/16, 730 KB)."""
    from spotlight.detect import YoloDetector

    det = YoloDetector.from_config(scale="n", nc=1, names=["a"], width=0.0625, depth=0.1, seed=0)
    return det.save(tmp_path_factory.mktemp("small") / "small.safetensors", half=True)


@pytest.fixture(scope="module")
def crafted(
    tmp_path_factory: pytest.TempPathFactory, real_pt: Path, small_st: Path
) -> dict[str, dict[str, Any]]:
    root = tmp_path_factory.mktemp("crafted")
    paths: dict[str, Path] = {}
    for i, (name, (build, _)) in enumerate(CASES.items()):
        d = root / f"{i:03d}"
        d.mkdir()
        paths[name] = build(d, real_pt, small_st)
    results = run_cases(list(paths.values()), [real_pt, small_st])
    by_name = {name: {**results[str(p)], "name": name} for name, p in paths.items()}
    print("\n" + summary(by_name, "crafted"))
    return by_name


# ------------------------------------------------------------------------------------------------
# the tests
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(CASES))
def test_crafted_file_is_refused_within_bounds(
    name: str, crafted: dict[str, dict[str, Any]]
) -> None:
    r = crafted[name]
    check_bounds(r)
    assert r["outcome"] == "refused", f"{name} loaded: {r}"
    expected = {f.value for f in CASES[name][1]}
    assert r["failure"] in expected, f"{name}: {r['failure']} ({r['message']}), want {expected}"
    if r["failure"].endswith("_limit"):
        assert "LoadLimits." in r["message"], r["message"]


def test_real_checkpoints_load_within_bounds(real_pt: Path, small_st: Path) -> None:
    results = run_cases([real_pt, small_st], [real_pt, small_st])
    print("\n" + summary(results, "real"))
    for r in results.values():
        check_bounds(r)
        assert r["outcome"] == "ok", r


def test_the_harness_enforces_the_memory_cap(tmp_path: Path) -> None:
    """A legitimate file that needs more than the cap is reported as ``memory``, not as a pass."""
    big = tmp_path / "big.pt"  # a 96 MiB tensor under a 32 MiB cap
    write_pt(big, prog(tensor(storage("0", 24 << 20), 0, (24 << 20,), (1,))), {"0": _flt(24 << 20)})
    results = run_cases([big], [], cap_mb=32)
    assert results[str(big)]["outcome"] == "memory", results


def _mutate(rnd: random.Random, data: bytes, lo: int = 0, hi: int | None = None) -> bytes:
    buf = bytearray(data)
    hi = len(buf) if hi is None else min(hi, len(buf))
    for _ in range(rnd.randint(1, 4)):
        buf[rnd.randrange(lo, hi)] = rnd.randrange(256)
    return bytes(buf)


_EXTREME_I4 = [0, 1, -1, 2**31 - 1, -(2**31), 10**9]
_EXTREME_F8 = [float("nan"), float("inf"), -float("inf"), 1e308, 0.0, -0.0, 1e-308, 1e6]


def _pickle_value_edit(rnd: random.Random, pkl: bytes, ops: list[tuple[str, int]]) -> bytes:
    """Replace the argument of a random number opcode by an extreme value of the same width."""
    name, pos = rnd.choice(ops)
    buf = bytearray(pkl)
    if name == "BININT":
        struct.pack_into("<i", buf, pos + 1, rnd.choice(_EXTREME_I4))
    elif name == "BINFLOAT":
        struct.pack_into(">d", buf, pos + 1, rnd.choice(_EXTREME_F8))
    elif name == "BININT2":
        struct.pack_into("<H", buf, pos + 1, rnd.choice([0, 1, 65535]))
    else:  # BININT1
        buf[pos + 1] = rnd.choice([0, 1, 255])
    return bytes(buf)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rnd=st.randoms(use_true_random=False))
def test_mutated_real_pt_files(rnd: random.Random, real_pt: Path) -> None:
    """The real checkpoint with its zip structure, pickle bytes, pickled numbers or tensor bytes
    mutated, or cut short: each loads or is refused, within the bounds."""
    import pickletools

    raw = real_pt.read_bytes()
    with zipfile.ZipFile(real_pt) as zf:
        members = [(i.filename, zf.read(i.filename)) for i in zf.infolist()]
    pkl = next(d for n, d in members if n.endswith("/data.pkl"))
    number_ops = [(op.name, pos) for op, _, pos in pickletools.genops(pkl)
                  if op.name in {"BININT", "BININT1", "BININT2", "BINFLOAT"} and pos is not None]  # fmt: skip
    records = [n for n, _ in members if "/data/" in n]
    with tempfile.TemporaryDirectory() as tmp:
        paths, kinds = [], collections.Counter()
        for i in range(20):
            p = Path(tmp) / f"m{i:02d}.pt"
            kind = rnd.choice(["raw-head", "raw-central", "truncate", "pickle-bytes",
                               "pickle-number", "pickle-cut", "record-bytes"])  # fmt: skip
            kinds[kind] += 1
            if kind == "raw-head":
                p.write_bytes(_mutate(rnd, raw, 0, 4096))
            elif kind == "raw-central":
                p.write_bytes(_mutate(rnd, raw, len(raw) - 40_000))
            elif kind == "truncate":
                p.write_bytes(raw[: rnd.randrange(len(raw))])
            else:
                victim = rnd.choice(records) if kind == "record-bytes" else None
                with zipfile.ZipFile(p, "w") as zout:
                    for name, data in members:
                        if name.endswith("/data.pkl") and kind == "pickle-bytes":
                            data = _mutate(rnd, data)
                        elif name.endswith("/data.pkl") and kind == "pickle-number":
                            data = _pickle_value_edit(rnd, data, number_ops)
                        elif name.endswith("/data.pkl") and kind == "pickle-cut":
                            data = data[: rnd.randrange(len(data))]
                        elif name == victim and data:
                            data = _mutate(rnd, data)
                        zout.writestr(name, data)
            paths.append(p)
        results = run_cases(paths, [real_pt])
        print("\n" + summary(results, f"mutated .pt {dict(kinds)}"))
        for r in results.values():
            check_bounds(r)


_ODD = ["", "nc", "Conv", "C2f", "Detect", "nn.Upsample", "Concat", "SPPF", "x", "n", "1e999",
        "((1))", "__import__('os')", "None", "nearest", "-1", "\udcff", "9" * 300]  # fmt: skip


def _rand_json(rnd: random.Random, depth: int = 0) -> Any:
    kind = rnd.randrange(8 if depth < 3 else 6)
    if kind == 0:
        return None
    if kind == 1:
        return rnd.choice([True, False])
    if kind == 2:
        return rnd.choice([0, 1, -1, 3, 16, 2**31, 2**63, 10**30, -(10**30), rnd.randint(-99, 99)])
    if kind == 3:
        return rnd.choice([0.0, 0.33, 1.25, -1.0, 1e-300, 1e300, rnd.uniform(-10, 10)])
    if kind in (4, 5):
        return rnd.choice(_ODD)
    if kind == 6:
        return [_rand_json(rnd, depth + 1) for _ in range(rnd.randrange(5))]
    return {rnd.choice(["a", "nc", "depth", ""]): _rand_json(rnd, depth + 1) for _ in range(3)}


_FIELDS = ["format_version", "task", "names", "fused", "imgsz", "stride", "model", "model.nc",
           "model.depth", "model.width", "model.max_channels", "model.scale", "model.reg_max",
           "model.backbone", "model.head"]  # fmt: skip


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rnd=st.randoms(use_true_random=False))
def test_mutated_safetensors_files(rnd: random.Random, small_st: Path) -> None:
    """A real library-written safetensors with a metadata field, an architecture cell, header
    bytes or tensor bytes mutated, or cut short: each loads or is refused, within the bounds."""
    from spotlight.detect._model import YOLOV8_BACKBONE, YOLOV8_HEAD

    raw = small_st.read_bytes()
    n_header = 8 + struct.unpack_from("<Q", raw)[0]
    with tempfile.TemporaryDirectory() as tmp:
        paths, kinds = [], collections.Counter()
        for i in range(24):
            p = Path(tmp) / f"m{i:02d}.safetensors"
            kind = rnd.choice(["field", "row", "header-bytes", "data-bytes", "truncate"])
            kinds[kind] += 1
            if kind == "field":
                value = _rand_json(rnd)
                with contextlib.suppress(UnicodeEncodeError):  # a lone surrogate: not writable
                    write_st(p, small_st, **{rnd.choice(_FIELDS): value})
                if not p.exists():
                    write_st(p, small_st, **{"model.scale": "\\udcff"})
            elif kind == "row":
                part = rnd.choice(["backbone", "head"])
                rows = json.loads(
                    json.dumps(YOLOV8_BACKBONE if part == "backbone" else YOLOV8_HEAD)
                )
                rows[rnd.randrange(len(rows))][rnd.randrange(4)] = _rand_json(rnd)
                write_st(p, small_st, **{f"model.{part}": rows})
            elif kind == "header-bytes":
                p.write_bytes(_mutate(rnd, raw, 0, n_header))
            elif kind == "data-bytes":
                p.write_bytes(_mutate(rnd, raw, n_header))
            else:
                p.write_bytes(raw[: rnd.randrange(len(raw))])
            paths.append(p)
        results = run_cases(paths, [small_st])
        print("\n" + summary(results, f"mutated .safetensors {dict(kinds)}"))
        for r in results.values():
            check_bounds(r)
