"""Checkpoint reading and writing: ultralytics ``.pt`` via a restricted unpickler, and safetensors.

The pickle of an ultralytics ``.pt`` is read by :mod:`spotlight.detect._unpickle` (no code from the
file ever runs); the resulting placeholder tree is walked here to recover the ``state_dict``,
``yaml``, ``names`` and ``stride``, and loaded into :class:`~spotlight.detect._model.YoloV8`.
"""

from __future__ import annotations

import contextlib
import importlib.resources
import json
import logging
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from spotlight.detect._model import (
    SCALES,
    YOLOV8_BACKBONE,
    YOLOV8_HEAD,
    ModelConfig,
    YoloV8,
    _literal,
)
from spotlight.detect._unpickle import (
    Placeholder,
    RestrictedUnpickler,
    read_torch_pickle,
    unpickle_bytes,
)
from spotlight.errors import CheckpointError, CheckpointFailure, InvalidInputError

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "LoadedCheckpoint",
    "RestrictedUnpickler",
    "checkpoint_from_object",
    "load_checkpoint",
    "load_safetensors",
    "load_ultralytics_pt",
    "packaged_weights",
    "read_torch_pickle",
    "save_safetensors",
    "unpickle_bytes",
]

logger = logging.getLogger(__name__)

FORMAT_NAME = "spotlight-yolov8"
FORMAT_VERSION = 1
_META_KEY = "spotlight"
_DEFAULT_WEIGHTS = ("weights", "default.safetensors")

_TASK_BY_MODEL = {
    "DetectionModel": "detect",
    "SegmentationModel": "segment",
    "PoseModel": "pose",
    "ClassificationModel": "classify",
    "OBBModel": "obb",
    "WorldModel": "world (open-vocabulary detect)",
    "YOLOEModel": "yoloe",
    "YOLOESegModel": "yoloe-segment",
    "RTDETRDetectionModel": "rtdetr",
}
_TASK_BY_HEAD = {
    "Detect": "detect",
    "Segment": "segment",
    "Pose": "pose",
    "Classify": "classify",
    "OBB": "obb",
    "WorldDetect": "world (open-vocabulary detect)",
    "v10Detect": "yolov10 detect (end-to-end)",
    "RTDETRDecoder": "rtdetr",
}


# ------------------------------------------------------------------------------------------------
# placeholder tree → state_dict + attributes
# ------------------------------------------------------------------------------------------------
def _module_state_dict(root: Placeholder) -> dict[str, Tensor]:
    out: dict[str, Tensor] = {}

    def walk(mod: Any, prefix: str, depth: int) -> None:
        if depth > 64:
            raise CheckpointError(
                "corrupt checkpoint: module tree too deep", failure=CheckpointFailure.CORRUPT
            )
        if not isinstance(mod, Placeholder):
            return
        st = mod.state
        params = st.get("_parameters") or {}
        buffers = st.get("_buffers") or {}
        non_persistent = st.get("_non_persistent_buffers_set") or set()
        for name, t in list(params.items()) + [
            (n, b) for n, b in buffers.items() if n not in non_persistent
        ]:
            if t is None:
                continue
            if not isinstance(t, Tensor):
                raise CheckpointError(
                    f"corrupt checkpoint: {prefix}{name} is not a tensor",
                    failure=CheckpointFailure.CORRUPT,
                )
            out[f"{prefix}{name}"] = t
        for name, child in (st.get("_modules") or {}).items():
            if child is not None:
                walk(child, f"{prefix}{name}.", depth + 1)

    walk(root, "", 0)
    return out


def _layer_classes(root: Placeholder) -> list[str]:
    seq = (root.state.get("_modules") or {}).get("model")
    if not isinstance(seq, Placeholder):
        return []
    return [
        type(m).qualname if isinstance(m, Placeholder) else type(m).__name__
        for m in (seq.state.get("_modules") or {}).values()
    ]


def _names_list(names: Any, nc: int) -> list[str]:
    if isinstance(names, Mapping):
        try:
            items = sorted((int(k), str(v)) for k, v in names.items())
        except (TypeError, ValueError) as exc:
            raise CheckpointError(
                f"checkpoint names are not {{int: str}}: {names!r:.120}",
                failure=CheckpointFailure.METADATA,
            ) from exc
        if [k for k, _ in items] != list(range(len(items))):
            raise CheckpointError(
                f"checkpoint names have non-contiguous ids: {names!r:.120}",
                failure=CheckpointFailure.METADATA,
            )
        out = [v for _, v in items]
    elif isinstance(names, (list, tuple)):
        out = [str(v) for v in names]
    else:
        out = [f"class{i}" for i in range(nc)]
    if len(out) != nc:
        raise CheckpointError(
            f"checkpoint has {len(out)} class names for nc={nc}", failure=CheckpointFailure.MISMATCH
        )
    return out


def _norm_rows(rows: Any) -> Any:
    return json.loads(json.dumps(rows, default=str).replace('"None"', "null"))


def _config_from_yaml(yaml: Mapping[str, Any], nc: int, reg_max: int) -> ModelConfig:
    if yaml.get("activation") not in (None, "nn.SiLU()"):
        raise CheckpointError(
            f"unsupported activation {yaml.get('activation')!r} (YOLOv8 uses SiLU)",
            failure=CheckpointFailure.UNSUPPORTED,
        )
    max_channels: float = 1 << 30
    depth = float(yaml.get("depth_multiple", 1.0))
    width = float(yaml.get("width_multiple", 1.0))
    scale = None
    scales = yaml.get("scales")
    if isinstance(scales, Mapping) and scales:
        scale = yaml.get("scale") or next(iter(scales))
        try:
            depth, width, max_channels = (float(v) for v in scales[scale])
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(
                f"checkpoint yaml has a bad scale {scale!r}", failure=CheckpointFailure.UNSUPPORTED
            ) from exc
    backbone = _norm_rows(yaml.get("backbone"))
    head = _norm_rows(yaml.get("head"))
    if backbone is None or head is None:
        raise CheckpointError(
            "checkpoint yaml has no backbone/head", failure=CheckpointFailure.METADATA
        )
    std_b, std_h = _norm_rows(YOLOV8_BACKBONE), _norm_rows(YOLOV8_HEAD)
    is_std = backbone == std_b and head == std_h
    if is_std and scale in SCALES and SCALES[str(scale)] != (depth, width, int(max_channels)):
        scale = None
    return ModelConfig(
        nc=nc,
        depth=depth,
        width=width,
        max_channels=int(min(max_channels, 1 << 30)),
        scale=str(scale) if (is_std and scale in SCALES) else None,
        reg_max=reg_max,
        backbone=None
        if is_std
        else [[r[0], r[1], r[2], [_literal(a, nc) for a in r[3]]] for r in backbone],
        head=None
        if is_std
        else [[r[0], r[1], r[2], [_literal(a, nc) for a in r[3]]] for r in head],
    )


def _config_from_state_dict(sd: Mapping[str, Tensor]) -> tuple[ModelConfig, bool]:
    """Infer a standard scale from tensor shapes (for bare state_dicts with no metadata)."""
    try:
        nc = int(sd["model.22.cv3.0.2.weight"].shape[0])
        reg_max = int(sd["model.22.cv2.0.2.weight"].shape[0]) // 4
    except KeyError as exc:
        raise CheckpointError(
            "state_dict is not a YOLOv8 detection model (no model.22.cv2/cv3 head weights)",
            failure=CheckpointFailure.UNSUPPORTED,
        ) from exc
    fused = not any(".bn." in k for k in sd)
    for scale, (d, w, mc) in SCALES.items():
        cfg = ModelConfig(nc=nc, depth=d, width=w, max_channels=mc, scale=scale, reg_max=reg_max)
        ref = YoloV8(cfg)
        if fused:
            ref.fuse()
        ref_sd = ref.state_dict()
        if set(ref_sd) == set(sd) and all(ref_sd[k].shape == sd[k].shape for k in sd):
            return cfg, fused
    raise CheckpointError(
        "state_dict does not match any standard YOLOv8 scale (n/s/m/l/x); custom models need "
        "metadata (save them with YoloDetector.save)",
        failure=CheckpointFailure.UNSUPPORTED,
    )


@dataclass
class LoadedCheckpoint:
    """A checkpoint turned into a model plus its metadata."""

    model: YoloV8
    names: list[str]
    source_format: str
    imgsz: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _build_and_load(
    cfg: ModelConfig, sd: Mapping[str, Tensor], *, fused: bool, where: str
) -> YoloV8:
    try:
        model = YoloV8(cfg)
    except InvalidInputError as exc:
        raise CheckpointError(
            f"{where}: unsupported architecture: {exc}", failure=CheckpointFailure.UNSUPPORTED
        ) from exc
    if fused:
        model.fuse()
    sd32 = {k: (v.float() if v.is_floating_point() else v) for k, v in sd.items()}
    result = model.load_state_dict(sd32, strict=False)
    if result.missing_keys or result.unexpected_keys:
        raise CheckpointError(
            f"{where}: weights do not match YOLOv8 ({cfg.scale or 'custom'}, nc={cfg.nc}): "
            f"missing {result.missing_keys[:4]}{'…' if len(result.missing_keys) > 4 else ''}, "
            f"unexpected {result.unexpected_keys[:4]}"
            f"{'…' if len(result.unexpected_keys) > 4 else ''}",
            failure=CheckpointFailure.MISMATCH,
        )
    return model.eval()


def _safe_load_state_dict(
    cfg: ModelConfig, sd: Mapping[str, Tensor], *, fused: bool, where: str
) -> YoloV8:
    try:
        return _build_and_load(cfg, sd, fused=fused, where=where)
    except RuntimeError as exc:  # shape mismatch from load_state_dict
        raise CheckpointError(
            f"{where}: weights do not match the architecture: {exc}",
            failure=CheckpointFailure.MISMATCH,
        ) from exc


def load_ultralytics_pt(path: str | Path) -> LoadedCheckpoint:
    """Load an ultralytics-format ``.pt`` detection checkpoint without executing pickled code.

    Accepts ``{"model": DetectionModel, "ema": ..., ...}`` dicts as ultralytics writes them (the EMA
    weights are used when present, as ultralytics does), a pickled ``DetectionModel`` itself, or a
    plain ``state_dict`` of a standard scale (also nested as ``{"model": state_dict}``).

    Raises:
        UnsafeCheckpointError: If the pickle references a global outside the allow-list.
        CheckpointError: For a corrupt file, a non-detection task (naming it) or mismatching weights.
    """
    return checkpoint_from_object(read_torch_pickle(path), where=str(path))


def checkpoint_from_object(obj: Any, *, where: str) -> LoadedCheckpoint:
    """Turn an unpickled (placeholder) object into a :class:`LoadedCheckpoint`.

    Raises:
        CheckpointError: For a non-detection task, a structure that is not an ultralytics
            checkpoint / state_dict, or mismatching weights.
    """
    try:
        return _from_object(obj, where)
    except CheckpointError:
        raise
    except (TypeError, AttributeError, ValueError, KeyError, IndexError, RuntimeError) as exc:
        # a well-formed pickle whose contents do not have the expected structure
        raise CheckpointError(
            f"{where}: unexpected checkpoint structure ({type(exc).__name__}: {exc})",
            failure=CheckpointFailure.CORRUPT,
        ) from exc


def _from_object(obj: Any, p: str) -> LoadedCheckpoint:
    top: Mapping[str, Any] = obj if isinstance(obj, Mapping) else {"model": obj}
    model_obj = top.get("ema") or top.get("model")
    train_args = top.get("train_args") if isinstance(top.get("train_args"), Mapping) else {}
    assert isinstance(train_args, Mapping)
    if model_obj is None and top and all(isinstance(v, Tensor) for v in top.values()):
        model_obj = dict(top)
    if isinstance(model_obj, Mapping) and all(isinstance(v, Tensor) for v in model_obj.values()):
        sd = {str(k): v for k, v in model_obj.items()}
        cfg, fused = _config_from_state_dict(sd)
        names_any = top.get("names")
        names = _names_list(names_any, cfg.nc)
        model = _safe_load_state_dict(cfg, sd, fused=fused, where=str(p))
        return LoadedCheckpoint(model, names, "state_dict")
    if not isinstance(model_obj, Placeholder):
        raise CheckpointError(
            f"{p}: expected an ultralytics checkpoint (a dict with a 'model' DetectionModel) or a "
            f"state_dict, got {type(model_obj).__name__}",
            failure=CheckpointFailure.FORMAT,
        )
    cls_name = model_obj.qualname.rsplit(".", 1)[-1]
    layers = _layer_classes(model_obj)
    head_name = layers[-1].rsplit(".", 1)[-1] if layers else ""
    task = _TASK_BY_MODEL.get(cls_name) or _TASK_BY_HEAD.get(head_name)
    arg_task = train_args.get("task")
    if task != "detect" or head_name != "Detect" or arg_task not in (None, "detect"):
        held = (
            task
            if task and task != "detect"
            else (arg_task or _TASK_BY_HEAD.get(head_name) or cls_name)
        )
        raise CheckpointError(
            f"{p}: this checkpoint holds a {held!r} model ({model_obj.qualname}, head {head_name or '?'}); "
            "only 'detect' models are supported",
            failure=CheckpointFailure.WRONG_TASK,
        )
    st = model_obj.state
    sd = _module_state_dict(model_obj)
    head_obj = ((st.get("_modules") or {}).get("model")).state["_modules"][str(len(layers) - 1)]  # type: ignore[union-attr]
    head_state = head_obj.state if isinstance(head_obj, Placeholder) else {}
    if head_state.get("end2end") or head_state.get("_end2end"):
        raise CheckpointError(
            f"{p}: end-to-end (NMS-free) heads are not supported",
            failure=CheckpointFailure.UNSUPPORTED,
        )
    nc_any = st.get("nc", head_state.get("nc"))
    yaml = st.get("yaml")
    if not isinstance(yaml, Mapping):
        raise CheckpointError(
            f"{p}: checkpoint model has no 'yaml' architecture description",
            failure=CheckpointFailure.METADATA,
        )
    try:
        nc = int(nc_any if nc_any is not None else yaml["nc"])
        reg_max = int(head_state.get("reg_max", 16))
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(
            f"{p}: checkpoint does not state nc/reg_max", failure=CheckpointFailure.METADATA
        ) from exc
    cfg = _config_from_yaml(yaml, nc, reg_max)
    fused = not any(".bn." in k for k in sd) and any(k.endswith(".conv.bias") for k in sd)
    model = _safe_load_state_dict(cfg, sd, fused=fused, where=str(p))
    stride = st.get("stride")
    if isinstance(stride, Tensor) and not torch.equal(stride.float().flatten(), model.stride):
        raise CheckpointError(
            f"{p}: checkpoint stride {stride.tolist()} differs from the architecture's "
            f"{model.stride.tolist()}",
            failure=CheckpointFailure.MISMATCH,
        )
    names = _names_list(st.get("names", top.get("names")), nc)
    imgsz_any = train_args.get("imgsz")
    imgsz = int(imgsz_any) if isinstance(imgsz_any, int) else None
    extra = {k: top[k] for k in ("version", "date") if isinstance(top.get(k), str)}
    logger.debug("loaded ultralytics checkpoint %s: %s", p, cfg)
    return LoadedCheckpoint(model, names, "ultralytics", imgsz=imgsz, extra=extra)


# ------------------------------------------------------------------------------------------------
# safetensors
# ------------------------------------------------------------------------------------------------
def _meta_from(path: Path, header: Mapping[str, str] | None) -> dict[str, Any]:
    text = (header or {}).get(_META_KEY)
    if text is None:
        side = path.with_suffix(".json")
        if not side.is_file():
            raise CheckpointError(
                f"{path}: no spotlight metadata (neither in the safetensors header nor in {side.name})",
                failure=CheckpointFailure.METADATA,
            )
        text = side.read_text(encoding="utf-8")
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CheckpointError(
            f"{path}: metadata is not valid JSON: {exc}", failure=CheckpointFailure.METADATA
        ) from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        raise CheckpointError(
            f"{path}: metadata format is not {FORMAT_NAME!r}", failure=CheckpointFailure.METADATA
        )
    if int(meta.get("format_version", 0)) > FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: metadata format_version {meta.get('format_version')} is newer than this "
            f"library's {FORMAT_VERSION}",
            failure=CheckpointFailure.METADATA,
        )
    return meta


def load_safetensors(path: str | Path) -> LoadedCheckpoint:
    """Load the library's own ``.safetensors`` (+ JSON metadata) format.

    The metadata is read from the safetensors header (key ``"spotlight"``), or else from a sidecar
    ``<stem>.json``.

    Raises:
        CheckpointError: If the file or its metadata is missing/corrupt, the task is not ``detect``,
            or the tensors do not match the described model.
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"checkpoint not found: {p}", failure=CheckpointFailure.NOT_FOUND)
    from safetensors import safe_open

    try:
        with safe_open(str(p), framework="pt") as f:
            header = f.metadata()
            sd = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open API)
    except Exception as exc:  # safetensors raises its own untyped errors
        raise CheckpointError(
            f"{p}: not a valid safetensors file ({exc})", failure=CheckpointFailure.FORMAT
        ) from exc
    meta = _meta_from(p, header)
    task = meta.get("task", "detect")
    if task != "detect":
        raise CheckpointError(
            f"{p}: this checkpoint holds a {task!r} model; only 'detect' is supported",
            failure=CheckpointFailure.WRONG_TASK,
        )
    try:
        cfg = ModelConfig.from_dict(meta["model"])
        names = [str(n) for n in meta["names"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(
            f"{p}: metadata lacks a valid 'model'/'names' entry ({exc})",
            failure=CheckpointFailure.METADATA,
        ) from exc
    if len(names) != cfg.nc:
        raise CheckpointError(
            f"{p}: {len(names)} names for nc={cfg.nc}", failure=CheckpointFailure.MISMATCH
        )
    model = _safe_load_state_dict(cfg, sd, fused=bool(meta.get("fused", False)), where=str(p))
    imgsz = meta.get("imgsz")
    return LoadedCheckpoint(
        model, names, "safetensors", imgsz=int(imgsz) if isinstance(imgsz, int) else None,
        extra={k: v for k, v in meta.items() if k not in {"model", "names"}},
    )  # fmt: skip


def save_safetensors(
    path: str | Path,
    model: YoloV8,
    names: list[str],
    *,
    imgsz: int | None = None,
    sidecar: bool = True,
    half: bool = False,
) -> Path:
    """Write ``model`` as ``.safetensors`` with the metadata in the header (and a ``.json`` sidecar).

    Args:
        path: Output path; ``.safetensors`` is appended when it has another suffix.
        model: The network (fused or not; the metadata records which).
        names: Class names, ``len == model.nc``.
        imgsz: Training image size to record (informational).
        sidecar: Also write ``<stem>.json`` with the same metadata, for people and other tools.
        half: Store floating tensors as float16 (they are cast back to float32 on load).

    Returns:
        The path written.
    """
    from safetensors.torch import save_file

    p = Path(path)
    if p.suffix != ".safetensors":
        p = p.with_name(p.name + ".safetensors")
    if len(names) != model.nc:
        raise InvalidInputError(f"names: {len(names)} names for nc={model.nc}", argument="names")
    meta = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "task": "detect",
        "names": list(names),
        "model": model.config.to_dict(),
        "stride": model.stride.tolist(),
        "fused": bool(model.fused),
        "imgsz": imgsz,
    }
    tensors = {}
    for k, v in model.state_dict().items():
        t = v.detach().to("cpu")
        if half and t.is_floating_point():
            t = t.half()
        tensors[k] = t.contiguous().clone()
    text = json.dumps(meta)
    p.parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(p), metadata={_META_KEY: text})
    if sidecar:
        p.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return p


def load_checkpoint(path: str | Path) -> LoadedCheckpoint:
    """Load ``.pt`` (ultralytics or state_dict, restricted unpickler) or ``.safetensors``.

    The format is chosen by content (a zip archive → torch; otherwise safetensors), not by suffix.

    Raises:
        UnsafeCheckpointError: For a pickle global outside the allow-list.
        CheckpointError: For a missing, corrupt or unsupported file.
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"checkpoint not found: {p}", failure=CheckpointFailure.NOT_FOUND)
    if zipfile.is_zipfile(p):
        return load_ultralytics_pt(p)
    with p.open("rb") as fh:
        head = fh.read(16)
    if p.suffix == ".safetensors" or (len(head) >= 9 and head[8:9] == b"{"):
        return load_safetensors(p)
    raise CheckpointError(
        f"{p}: unknown checkpoint format (expected an ultralytics/torch .pt zip archive or "
        ".safetensors with spotlight metadata)",
        failure=CheckpointFailure.FORMAT,
    )


@contextlib.contextmanager
def packaged_weights() -> Iterator[Path]:
    """The path of the light-switch weights packaged with the library, while the context lasts.

    Raises:
        CheckpointError: If the packaged weights are not installed in this build.
    """
    res = importlib.resources.files("spotlight.detect").joinpath(*_DEFAULT_WEIGHTS)
    if not res.is_file():
        raise CheckpointError(
            "the packaged default detector weights (spotlight/detect/weights/"
            "default.safetensors) are not installed in this build; load a checkpoint with "
            "YoloDetector.from_checkpoint(path)",
            failure=CheckpointFailure.NOT_FOUND,
        )
    with importlib.resources.as_file(res) as p:
        yield p
