"""Persistence: versioned node-link JSON (atomic writes), GraphML and SceneFun3D-style export."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from spotlight.errors import InvalidInputError
from spotlight.scene_graph._graph import SceneGraphCore
from spotlight.scene_graph._records import (
    AttributeValue,
    ControlEvidence,
    OrientedBox,
    Relation,
    SceneNode,
)
from spotlight.types import ElementPose, MotionPrimitive

__all__ = [
    "FORMAT",
    "SCHEMA_VERSION",
    "atomic_write_text",
    "graph_from_document",
    "graph_to_document",
    "read_json",
    "scenefun3d_records",
    "write_graphml",
    "write_json",
]

logger = logging.getLogger(__name__)

_G = TypeVar("_G", bound=SceneGraphCore)

#: The ``format`` value of every scene-graph document.
FORMAT = "spotlight.scene_graph"
#: The version this library writes; older versions are migrated on read.
SCHEMA_VERSION = 1
#: ``version -> function`` that upgrades a document of that version by one step.
_MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {}

_Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class _Doc(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class _PrimitiveDoc(_Doc):
    type: Literal["translation", "rotation"]
    axis: _Vec3
    origin: _Vec3
    label: str = ""


class _PoseDoc(_Doc):
    center: _Vec3
    normal: _Vec3


class _BoxDoc(_Doc):
    center: _Vec3
    extent: _Vec3
    R_world_box: Annotated[list[_Vec3], Field(min_length=3, max_length=3)]


class _NodeDoc(_Doc):
    id: str
    label: str
    kind: Literal["object", "lamp", "switch", "door", "drawer"]
    centroid: _Vec3
    class_id: int | None = None
    box: _BoxDoc | None = None
    pose: _PoseDoc | None = None
    primitives: list[_PrimitiveDoc] = []
    state: Literal["on", "off"] | float | None = None
    confidence: float = 1.0
    provenance: str = ""
    attributes: dict[str, AttributeValue] = {}


class _EvidenceDoc(_Doc):
    interaction: str
    before_frame: str
    after_frame: str
    verdict: str
    confidence: float = 1.0


class _LinkDoc(_Doc):
    source: str
    target: str
    key: Literal["controls", "near", "on"]
    evidence: list[_EvidenceDoc] = []
    confidence: float = 1.0
    attributes: dict[str, AttributeValue] = {}


class _GraphDoc(_Doc):
    format: Literal["spotlight.scene_graph"]
    schema_version: Literal[1]
    directed: Literal[True] = True
    multigraph: Literal[True] = True
    graph: dict[str, AttributeValue] = {}
    nodes: list[_NodeDoc]
    links: list[_LinkDoc]


# ---------------------------------------------------------------------------- to / from documents
def _node_doc(n: SceneNode) -> dict[str, Any]:
    d: dict[str, Any] = {
        "id": n.id,
        "label": n.label,
        "kind": n.kind.value,
        "centroid": n.centroid.tolist(),
        "class_id": n.class_id,
        "box": None
        if n.box is None
        else {
            "center": n.box.center.tolist(),
            "extent": n.box.extent.tolist(),
            "R_world_box": n.box.R_world_box.tolist(),
        },
        "pose": None
        if n.pose is None
        else {"center": n.pose.center.tolist(), "normal": n.pose.normal.tolist()},
        "primitives": [
            {
                "type": p.type.value,
                "axis": p.axis.tolist(),
                "origin": p.origin.tolist(),
                "label": p.label,
            }
            for p in n.primitives
        ],
        "state": n.state,
        "confidence": n.confidence,
        "provenance": n.provenance,
        "attributes": dict(n.attributes),
    }
    return d


def _link_doc(r: Relation) -> dict[str, Any]:
    return {
        "source": r.source,
        "target": r.target,
        "key": r.kind.value,
        "evidence": [
            {
                "interaction": e.interaction,
                "before_frame": e.before_frame,
                "after_frame": e.after_frame,
                "verdict": e.verdict,
                "confidence": e.confidence,
            }
            for e in r.evidence
        ],
        "confidence": r.confidence,
        "attributes": dict(r.attributes),
    }


def graph_to_document(graph: SceneGraphCore) -> dict[str, Any]:
    """The versioned node-link document of ``graph`` (the layout of ``nx.node_link_data``)."""
    return {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "directed": True,
        "multigraph": True,
        "graph": dict(graph.metadata),
        "nodes": [_node_doc(n) for n in graph],
        "links": [_link_doc(r) for r in graph.relations()],
    }


def _migrate(document: Any) -> dict[str, Any]:
    if not isinstance(document, dict):
        raise InvalidInputError(
            f"document: expected a JSON object, got {type(document).__name__}", argument="document"
        )
    fmt = document.get("format")
    if fmt != FORMAT:
        raise InvalidInputError(
            f"document: not a spotlight scene graph (format {fmt!r}, expected {FORMAT!r})",
            argument="document",
        )
    version = document.get("schema_version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise InvalidInputError(
            f"document: schema_version must be an integer, got {version!r}", argument="document"
        )
    if version > SCHEMA_VERSION:
        raise InvalidInputError(
            f"document: scene-graph schema version {version} is newer than this spotlight "
            f"reads ({SCHEMA_VERSION}); upgrade spotlight",
            argument="document",
        )
    while version < SCHEMA_VERSION:
        step = _MIGRATIONS.get(version)
        if step is None:
            raise InvalidInputError(
                f"document: scene-graph schema version {version} is not supported "
                f"(this spotlight reads {SCHEMA_VERSION} and has no migration from {version})",
                argument="document",
            )
        document = step(document)
        version = int(document["schema_version"])
    out: dict[str, Any] = document
    return out


def graph_from_document(document: Any, cls: type[_G]) -> _G:
    """Validate a document (migrating older versions) and build a ``cls`` graph from it.

    Raises:
        InvalidInputError: For another format, an unsupported version or invalid content
            (the message says where).
    """
    doc = _migrate(document)
    try:
        parsed = _GraphDoc.model_validate(doc)
    except RecursionError as exc:
        raise InvalidInputError(
            "document: invalid scene graph: nested too deeply", argument="document"
        ) from exc
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise InvalidInputError(
            f"document: invalid scene graph at {where}: {first['msg']} ({exc.error_count()} error(s))",
            argument="document",
        ) from exc
    nodes = []
    for nd in parsed.nodes:
        nodes.append(
            SceneNode(
                id=nd.id,
                label=nd.label,
                centroid=np.array(nd.centroid),
                kind=nd.kind,  # type: ignore[arg-type]
                class_id=nd.class_id,
                box=None
                if nd.box is None
                else OrientedBox(
                    np.array(nd.box.center), np.array(nd.box.extent), np.array(nd.box.R_world_box)
                ),
                pose=None
                if nd.pose is None
                else ElementPose(np.array(nd.pose.center), np.array(nd.pose.normal)),
                primitives=tuple(
                    MotionPrimitive(p.type, np.array(p.axis), np.array(p.origin), p.label)  # type: ignore[arg-type]
                    for p in nd.primitives
                ),
                state=nd.state,
                confidence=nd.confidence,
                provenance=nd.provenance,
                attributes=nd.attributes,
            )
        )
    g = cls()
    g.add_nodes(nodes)
    g.metadata = dict(parsed.graph)
    for ld in parsed.links:
        g.add_relation(
            ld.source,
            ld.target,
            ld.key,
            evidence=[
                ControlEvidence(
                    e.interaction, e.before_frame, e.after_frame, e.verdict, e.confidence
                )
                for e in ld.evidence
            ],
            confidence=ld.confidence,
            attributes=ld.attributes,
        )
    return g


# ---------------------------------------------------------------------------- files
def _umask() -> int:
    """The process umask, read without changing it where the platform allows."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)  # no /proc: the classic set-and-restore
    os.umask(mask)
    return mask


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False  # our own temp files are removed as we go; one left here is an orphan
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _clean_orphans(p: Path) -> None:
    """Remove temp files of ``p`` left by writers that died (their pid is in the name)."""
    prefix = f".{p.name}."
    with contextlib.suppress(OSError):
        for entry in os.scandir(p.parent):
            name = entry.name
            if not (name.startswith(prefix) and name.endswith(".tmp")):
                continue
            pid, sep, _ = name[len(prefix) : -len(".tmp")].partition("-")
            if sep and pid.isdigit() and not _pid_alive(int(pid)):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)
                logger.info("removed %s, left by an interrupted write", entry.path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` through a temp file in the same folder, fsync and rename.

    A crash leaves either the old file or the new one, never a half-written file; the temp
    file a killed writer left (``.NAME.PID-XXXX.tmp``, its process gone) is removed by the next
    write to ``path``. A new file gets the mode the umask gives (``0o666 & ~umask``), a
    replaced file keeps its mode.

    Raises:
        InvalidInputError: If the folder does not exist or cannot be written.
    """
    p = Path(path)
    if not p.parent.is_dir():
        raise InvalidInputError(f"path: folder {str(p.parent)!r} does not exist", argument="path")
    _clean_orphans(p)
    try:
        mode = os.stat(p).st_mode & 0o7777
    except OSError:
        mode = 0o666 & ~_umask()
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.{os.getpid()}-", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise InvalidInputError(
            f"path: cannot write in {str(p.parent)!r}: {exc}", argument="path"
        ) from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            with contextlib.suppress(OSError):
                os.fchmod(fh.fileno(), mode)
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(p.parent)
    return p


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (a no-op where folders cannot be opened)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_file(path: str | os.PathLike[str], text: str) -> None:
    """:func:`atomic_write_text` with every OS failure (a folder at ``path``...) typed."""
    p = Path(path)
    if p.is_dir():
        raise InvalidInputError(f"path: {str(p)!r} is a folder, not a file", argument="path")
    try:
        atomic_write_text(p, text)
    except OSError as exc:
        raise InvalidInputError(f"path: cannot write {str(p)!r}: {exc}", argument="path") from exc


def write_json(
    graph: SceneGraphCore, path: str | os.PathLike[str], *, indent: int | None = None
) -> None:
    """Write ``graph`` as versioned JSON, atomically.

    Raises:
        InvalidInputError: Naming ``path`` if it is a folder, its folder does not exist or cannot
            be written; naming ``graph`` if it holds a value JSON cannot carry (NaN, inf).
    """
    try:
        text = json.dumps(graph_to_document(graph), indent=indent, allow_nan=False)
    except (ValueError, TypeError, RecursionError) as exc:
        raise InvalidInputError(
            f"graph: cannot be written as JSON: {exc}", argument="graph"
        ) from exc
    _write_file(path, text)
    logger.debug("wrote scene graph (%d nodes) to %s", len(graph), path)


#: Byte-order marks of encodings a scene-graph file is not in (it is UTF-8).
_FOREIGN_BOMS = (
    (b"\x00\x00\xfe\xff", "UTF-32-BE"),
    (b"\xff\xfe\x00\x00", "UTF-32-LE"),
    (b"\xfe\xff", "UTF-16-BE"),
    (b"\xff\xfe", "UTF-16-LE"),
)


def _decode(data: bytes, p: Path) -> str:
    """UTF-8 text of a scene-graph file (a UTF-8 byte-order mark is skipped)."""
    for bom, name in _FOREIGN_BOMS:
        if data.startswith(bom):
            raise InvalidInputError(
                f"path: {str(p)!r} is {name} (byte-order mark); scene-graph files are UTF-8",
                argument="path",
            )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"path: {str(p)!r} is not UTF-8: {exc}", argument="path") from exc


def _finite_float(text: str) -> float:
    value = float(text)
    if not np.isfinite(value):
        raise ValueError(f"number {text[:40]!r} is out of the float range")
    return value


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def read_json(path: str | os.PathLike[str], cls: type[_G]) -> _G:
    """Read a graph written by :func:`write_json` as a ``cls``.

    The file must be UTF-8 JSON (a UTF-8 byte-order mark is allowed); ``NaN``, ``Infinity`` and
    numbers beyond the float range are refused, as are integers of more than 4,300 digits and
    documents nested deeper than Python's recursion limit.

    Raises:
        InvalidInputError: Naming ``path`` for a missing or unreadable file, a folder, another
            encoding, invalid JSON or an invalid document.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InvalidInputError(f"path: cannot read {str(p)!r}: {exc}", argument="path") from exc
    text = _decode(data, p)
    try:
        doc = json.loads(text, parse_float=_finite_float, parse_constant=_no_constant)
    except RecursionError as exc:
        raise InvalidInputError(
            f"path: {str(p)!r} is not valid JSON: nested too deeply", argument="path"
        ) from exc
    except ValueError as exc:  # JSONDecodeError, an integer of too many digits, inf / NaN
        raise InvalidInputError(
            f"path: {str(p)!r} is not valid JSON: {exc}", argument="path"
        ) from exc
    try:
        return graph_from_document(doc, cls)
    except InvalidInputError as exc:
        raise InvalidInputError(f"path: {str(p)!r}: {exc}", argument="path") from exc


def write_graphml(graph: SceneGraphCore, path: str | os.PathLike[str]) -> None:
    """Export ``graph`` to GraphML (networkx writer), atomically.

    Node attributes: ``label``, ``kind``, ``class_id`` (-1 when none), ``centroid_x/y/z``,
    ``confidence``, ``provenance``, ``state`` (``""`` when none), ``has_pose`` and
    ``pose_center_*``/``pose_normal_*`` (0 when none), and ``box``, ``primitives``,
    ``attributes`` as JSON strings. Edge attributes: ``kind``, ``confidence``, ``evidence``
    and ``attributes`` (JSON strings).
    """
    import networkx as nx

    out = nx.MultiDiGraph()
    for n in graph:
        doc = _node_doc(n)
        attrs: dict[str, Any] = {
            "label": n.label,
            "kind": n.kind.value,
            "class_id": -1 if n.class_id is None else n.class_id,
            "confidence": n.confidence,
            "provenance": n.provenance,
            "state": "" if n.state is None else str(n.state),
            "has_pose": n.pose is not None,
            "box": json.dumps(doc["box"]),
            "primitives": json.dumps(doc["primitives"]),
            "attributes": json.dumps(doc["attributes"]),
        }
        for axis, v in zip("xyz", n.centroid, strict=True):
            attrs[f"centroid_{axis}"] = float(v)
        center = n.pose.center if n.pose is not None else np.zeros(3)
        normal = n.pose.normal if n.pose is not None else np.zeros(3)
        for axis, c, nv in zip("xyz", center, normal, strict=True):
            attrs[f"pose_center_{axis}"] = float(c)
            attrs[f"pose_normal_{axis}"] = float(nv)
        out.add_node(n.id, **attrs)
    for r in graph.relations():
        doc = _link_doc(r)
        out.add_edge(
            r.source,
            r.target,
            key=r.kind.value,
            kind=r.kind.value,
            confidence=r.confidence,
            evidence=json.dumps(doc["evidence"]),
            attributes=json.dumps(doc["attributes"]),
        )
    text = "\n".join(nx.generate_graphml(out))
    _write_file(path, text)


def scenefun3d_records(graph: SceneGraphCore, *, visit_id: str = "") -> dict[str, Any]:
    """SceneFun3D-style annotation and motion records of the nodes that have primitives.

    SceneFun3D describes each functional element by an ``annot_id`` and each motion by
    ``motion_type`` (``"trans"``/``"rot"``), ``motion_dir`` and an origin. It indexes the origin
    into its laser scan (``motion_origin_idx``); here there is no scan, so the origin is given as
    world coordinates in ``motion_origin``.
    """
    annotations: list[dict[str, Any]] = []
    motions: list[dict[str, Any]] = []
    for n in graph:
        if not n.primitives:
            continue
        annotations.append(
            {
                "annot_id": n.id,
                "label": n.label,
                "center": n.position.tolist(),
                "confidence": n.confidence,
            }
        )
        for p in n.primitives:
            motions.append({"annot_id": n.id, **p.to_scenefun3d(), "label": p.label})
    return {"visit_id": visit_id, "annotations": annotations, "motions": motions}
