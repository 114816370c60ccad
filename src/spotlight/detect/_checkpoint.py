"""Checkpoint reading and writing: ultralytics ``.pt`` via a restricted unpickler, and safetensors.

The pickle of an ultralytics ``.pt`` is read by :mod:`spotlight.detect._unpickle` (no code from the
file ever runs); the resulting placeholder tree is walked here to recover the ``state_dict``,
``yaml``, ``names`` and ``stride``, and loaded into :class:`~spotlight.detect._model.YoloV8`.

Every reader takes ``limits`` (a :class:`~spotlight.detect._limits.LoadLimits`): the archive, the
pickle, the tensors, the safetensors header and metadata and the size of the described network
are all checked before anything that large is allocated, and the network's weights are matched
key by key and shape by shape against its ``meta``-device twin before it is built. Whatever a file
holds, these functions raise only ``SpotlightError`` subclasses.
"""

from __future__ import annotations

import contextlib
import importlib.resources
import json
import logging
import math
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from spotlight.detect._limits import (
    DEFAULT_LIMITS,
    LoadLimits,
    limit_error,
    typed_errors,
)
from spotlight.detect._model import (
    SCALES,
    YOLOV8_BACKBONE,
    YOLOV8_HEAD,
    ModelConfig,
    YoloV8,
    _literal,
    planned_state_dict,
    standard_config_for,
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
    "LoadLimits",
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
def _module_state_dict(
    root: Placeholder, limits: LoadLimits = DEFAULT_LIMITS, where: str = "checkpoint"
) -> dict[str, Tensor]:
    out: dict[str, Tensor] = {}
    visited = [0]

    def walk(mod: Any, prefix: str, depth: int) -> None:
        if depth > limits.max_nesting_depth:
            raise limit_error(
                where, "the depth of the module tree", "max_nesting_depth", depth,
                limits.max_nesting_depth, CheckpointFailure.PICKLE_LIMIT,
            )  # fmt: skip
        if not isinstance(mod, Placeholder):
            return
        visited[0] += 1
        if visited[0] > limits.max_modules:
            raise limit_error(
                where, "the modules walked (shared modules count each time)", "max_modules",
                visited[0], limits.max_modules, CheckpointFailure.MODEL_LIMIT,
            )  # fmt: skip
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
        children = st.get("_modules") or {}
        if not isinstance(children, Mapping):
            raise CheckpointError(
                f"{where}: corrupt checkpoint, {prefix or 'the model'} has non-mapping _modules",
                failure=CheckpointFailure.CORRUPT,
            )
        for name, child in children.items():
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


def _names_list(names: Any, nc: int, limits: LoadLimits = DEFAULT_LIMITS) -> list[str]:
    if isinstance(names, Mapping | list | tuple) and len(names) > limits.max_classes:
        raise limit_error(
            "checkpoint", "the number of class names", "max_classes", len(names),
            limits.max_classes, CheckpointFailure.MODEL_LIMIT,
        )  # fmt: skip
    if isinstance(names, Mapping | list | tuple) and not all(
        isinstance(v, str | int | float) and not isinstance(v, bool)
        for v in (names.values() if isinstance(names, Mapping) else names)
    ):
        raise CheckpointError(
            "checkpoint names are not strings", failure=CheckpointFailure.METADATA
        )
    if isinstance(names, Mapping):
        try:
            items = sorted((int(k), str(v)) for k, v in names.items())
        except (TypeError, ValueError) as exc:
            raise CheckpointError(
                f"checkpoint names are not {{int: str}}: {_brief(names)}",
                failure=CheckpointFailure.METADATA,
            ) from exc
        if [k for k, _ in items] != list(range(len(items))):
            raise CheckpointError(
                f"checkpoint names have non-contiguous ids: {_brief(names)}",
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


def _brief(obj: Any, n: int = 120) -> str:
    try:
        text = repr(obj)
    except (RecursionError, ValueError, TypeError, RuntimeError):
        return f"<{type(obj).__name__}>"
    return text if len(text) <= n else text[:n] + "…"


def _norm_rows(rows: Any) -> Any:
    return json.loads(json.dumps(rows, default=str).replace('"None"', "null"))


def _number(value: Any, what: str) -> float:
    """A finite real from the checkpoint's yaml (ints, floats or numeric strings), else METADATA."""
    if isinstance(value, str) and len(value) <= 32:
        with contextlib.suppress(ValueError):
            value = float(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CheckpointError(
            f"checkpoint yaml {what} is not a number: {_brief(value, 40)}",
            failure=CheckpointFailure.METADATA,
        )
    try:
        out = float(value)
    except OverflowError as exc:
        raise CheckpointError(
            f"checkpoint yaml {what} overflows: {_brief(value, 40)}",
            failure=CheckpointFailure.METADATA,
        ) from exc
    if not math.isfinite(out):
        raise CheckpointError(
            f"checkpoint yaml {what} is not finite: {out}", failure=CheckpointFailure.METADATA
        )
    return out


def _config_from_yaml(yaml: Mapping[str, Any], nc: int, reg_max: int) -> ModelConfig:
    if yaml.get("activation") not in (None, "nn.SiLU()"):
        raise CheckpointError(
            f"unsupported activation {yaml.get('activation')!r} (YOLOv8 uses SiLU)",
            failure=CheckpointFailure.UNSUPPORTED,
        )
    max_channels: float = 1 << 30
    depth = _number(yaml.get("depth_multiple", 1.0), "depth_multiple")
    width = _number(yaml.get("width_multiple", 1.0), "width_multiple")
    scale = None
    scales = yaml.get("scales")
    if isinstance(scales, Mapping) and scales:
        scale = yaml.get("scale") or next(iter(scales))
        row = scales.get(scale) if isinstance(scale, str) else None
        if not (isinstance(row, list | tuple) and len(row) == 3):
            raise CheckpointError(
                f"checkpoint yaml has a bad scale {_brief(scale, 40)}",
                failure=CheckpointFailure.UNSUPPORTED,
            )
        depth, width, max_channels = (_number(v, f"scales[{scale!r}]") for v in row)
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
        max_channels=int(min(max(max_channels, 0), 1 << 30)),
        scale=str(scale) if (is_std and scale in SCALES) else None,
        reg_max=reg_max,
        backbone=None
        if is_std
        else [[r[0], r[1], r[2], [_literal(a, nc) for a in r[3]]] for r in backbone],
        head=None
        if is_std
        else [[r[0], r[1], r[2], [_literal(a, nc) for a in r[3]]] for r in head],
    )


def _config_from_state_dict(
    sd: Mapping[str, Tensor], limits: LoadLimits = DEFAULT_LIMITS, where: str = "state_dict"
) -> tuple[ModelConfig, bool]:
    """Infer a standard scale from tensor shapes (for bare state_dicts with no metadata)."""
    cls_w, box_w = sd.get("model.22.cv3.0.2.weight"), sd.get("model.22.cv2.0.2.weight")
    if not (isinstance(cls_w, Tensor) and isinstance(box_w, Tensor)) or 0 in (
        cls_w.dim(),
        box_w.dim(),
    ):
        raise CheckpointError(
            "state_dict is not a YOLOv8 detection model (no model.22.cv2/cv3 head weights)",
            failure=CheckpointFailure.UNSUPPORTED,
        )
    nc, reg_max = int(cls_w.shape[0]), int(box_w.shape[0]) // 4
    fused = not any(".bn." in k for k in sd)
    shapes = {k: tuple(v.shape) for k, v in sd.items()}
    cfg = standard_config_for(
        shapes, nc=nc, reg_max=reg_max, fused=fused, limits=limits, where=where
    )
    if cfg is not None:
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
    cfg: ModelConfig,
    sd: Mapping[str, Tensor],
    *,
    fused: bool,
    where: str,
    limits: LoadLimits = DEFAULT_LIMITS,
) -> YoloV8:
    """Check ``cfg``'s size, match ``sd`` against its meta twin, then build and load it."""
    planned = planned_state_dict(cfg, fused=fused, limits=limits, where=where)
    missing = [k for k in planned if k not in sd]
    unexpected = [k for k in sd if k not in planned]
    if missing or unexpected:
        raise CheckpointError(
            f"{where}: weights do not match YOLOv8 ({cfg.scale or 'custom'}, nc={cfg.nc}): "
            f"missing {missing[:4]}{'…' if len(missing) > 4 else ''}, "
            f"unexpected {[k[:80] for k in unexpected[:4]]}{'…' if len(unexpected) > 4 else ''}",
            failure=CheckpointFailure.MISMATCH,
        )
    wrong = [k for k, shape in planned.items() if tuple(sd[k].shape) != tuple(shape)]
    if wrong:
        k = wrong[0]
        raise CheckpointError(
            f"{where}: weights do not match the architecture: {k} has shape "
            f"{list(sd[k].shape)}, the architecture needs {list(planned[k])}"
            f"{f' (and {len(wrong) - 1} more)' if len(wrong) > 1 else ''}",
            failure=CheckpointFailure.MISMATCH,
        )
    try:
        model = YoloV8(cfg)
    except InvalidInputError as exc:
        raise CheckpointError(
            f"{where}: unsupported architecture: {exc}", failure=CheckpointFailure.UNSUPPORTED
        ) from exc
    if fused:
        model.fuse()
    model.load_state_dict(dict(sd), strict=True)  # copy_ casts fp16/bf16 into the float32 params
    return model.eval()


def _safe_load_state_dict(
    cfg: ModelConfig,
    sd: Mapping[str, Tensor],
    *,
    fused: bool,
    where: str,
    limits: LoadLimits = DEFAULT_LIMITS,
) -> YoloV8:
    try:
        return _build_and_load(cfg, sd, fused=fused, where=where, limits=limits)
    except RuntimeError as exc:  # shape mismatch from load_state_dict
        raise CheckpointError(
            f"{where}: weights do not match the architecture: {str(exc)[:300]}",
            failure=CheckpointFailure.MISMATCH,
        ) from exc


def load_ultralytics_pt(
    path: str | Path, *, limits: LoadLimits = DEFAULT_LIMITS
) -> LoadedCheckpoint:
    """Load an ultralytics-format ``.pt`` detection checkpoint without executing pickled code.

    Accepts ``{"model": DetectionModel, "ema": ..., ...}`` dicts as ultralytics writes them (the EMA
    weights are used when present, as ultralytics does), a pickled ``DetectionModel`` itself, or a
    plain ``state_dict`` of a standard scale (also nested as ``{"model": state_dict}``).

    Args:
        path: The ``.pt`` file.
        limits: Bounds on the archive, pickle, tensors and described network (:class:`LoadLimits`).

    Raises:
        UnsafeCheckpointError: If the pickle references a global outside the allow-list.
        CheckpointError: For a corrupt file, a non-detection task (naming it), mismatching weights,
            or a file over one of ``limits`` (``failure`` names the kind, the message the field).
    """
    return checkpoint_from_object(
        read_torch_pickle(path, limits=limits), where=str(path), limits=limits
    )


def checkpoint_from_object(
    obj: Any, *, where: str, limits: LoadLimits = DEFAULT_LIMITS
) -> LoadedCheckpoint:
    """Turn an unpickled (placeholder) object into a :class:`LoadedCheckpoint`.

    Raises:
        CheckpointError: For a non-detection task, a structure that is not an ultralytics
            checkpoint / state_dict, mismatching weights, or a network over ``limits``.
    """
    with typed_errors(where):
        try:
            return _from_object(obj, where, limits)
        except CheckpointError:
            raise
        except (TypeError, AttributeError, ValueError, LookupError, RuntimeError) as exc:
            # a well-formed pickle whose contents do not have the expected structure
            raise CheckpointError(
                f"{where}: unexpected checkpoint structure ({type(exc).__name__}: {str(exc)[:200]})",
                failure=CheckpointFailure.CORRUPT,
            ) from exc


def _from_object(obj: Any, p: str, limits: LoadLimits) -> LoadedCheckpoint:
    top: Mapping[str, Any] = obj if isinstance(obj, Mapping) else {"model": obj}
    model_obj = top.get("ema") or top.get("model")
    train_args = top.get("train_args") if isinstance(top.get("train_args"), Mapping) else {}
    assert isinstance(train_args, Mapping)
    if model_obj is None and top and all(isinstance(v, Tensor) for v in top.values()):
        model_obj = dict(top)
    if isinstance(model_obj, Mapping) and all(isinstance(v, Tensor) for v in model_obj.values()):
        sd = {str(k): v for k, v in model_obj.items()}
        cfg, fused = _config_from_state_dict(sd, limits, p)
        names_any = top.get("names")
        names = _names_list(names_any, cfg.nc, limits)
        model = _safe_load_state_dict(cfg, sd, fused=fused, where=str(p), limits=limits)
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
    sd = _module_state_dict(model_obj, limits, p)
    head_obj = ((st.get("_modules") or {}).get("model")).state["_modules"][str(len(layers) - 1)]  # type: ignore[union-attr]
    head_state = head_obj.state if isinstance(head_obj, Placeholder) else {}
    if head_state.get("end2end") or head_state.get("_end2end"):
        raise CheckpointError(
            f"{p}: end-to-end (NMS-free) heads are not supported",
            failure=CheckpointFailure.UNSUPPORTED,
        )
    nc_any = st.get("nc", head_state.get("nc"))
    yaml = st.get("yaml")
    if isinstance(nc_any, bool) or not isinstance(nc_any, int | type(None)):
        raise CheckpointError(
            f"{p}: checkpoint nc is not an integer", failure=CheckpointFailure.METADATA
        )
    if not isinstance(yaml, Mapping):
        raise CheckpointError(
            f"{p}: checkpoint model has no 'yaml' architecture description",
            failure=CheckpointFailure.METADATA,
        )
    try:
        nc_val = nc_any if nc_any is not None else yaml["nc"]
        reg_val = head_state.get("reg_max", 16)
        if any(isinstance(v, bool) or not isinstance(v, int) for v in (nc_val, reg_val)):
            raise TypeError("nc and reg_max must be integers")
        nc, reg_max = int(nc_val), int(reg_val)
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(
            f"{p}: checkpoint does not state nc/reg_max", failure=CheckpointFailure.METADATA
        ) from exc
    cfg = _config_from_yaml(yaml, nc, reg_max)
    fused = not any(".bn." in k for k in sd) and any(k.endswith(".conv.bias") for k in sd)
    names_any = st.get("names", top.get("names"))
    if isinstance(names_any, Mapping | list | tuple) and len(names_any) > limits.max_classes:
        raise limit_error(
            p, "the number of class names", "max_classes", len(names_any), limits.max_classes,
            CheckpointFailure.MODEL_LIMIT,
        )  # fmt: skip
    model = _safe_load_state_dict(cfg, sd, fused=fused, where=str(p), limits=limits)
    stride = st.get("stride")
    if isinstance(stride, Tensor) and (
        stride.numel() != model.stride.numel()
        or not torch.equal(stride.float().flatten(), model.stride)
    ):
        got = stride.tolist() if stride.numel() <= 8 else f"<{stride.numel()} values>"
        raise CheckpointError(
            f"{p}: checkpoint stride {got} differs from the architecture's {model.stride.tolist()}",
            failure=CheckpointFailure.MISMATCH,
        )
    names = _names_list(names_any, nc, limits)
    imgsz_any = train_args.get("imgsz")
    imgsz = int(imgsz_any) if isinstance(imgsz_any, int) else None
    extra = {k: top[k] for k in ("version", "date") if isinstance(top.get(k), str)}
    logger.debug("loaded ultralytics checkpoint %s: %s", p, cfg)
    return LoadedCheckpoint(model, names, "ultralytics", imgsz=imgsz, extra=extra)


# ------------------------------------------------------------------------------------------------
# safetensors
# ------------------------------------------------------------------------------------------------
_META = CheckpointFailure.METADATA


def _json_depth(text: str) -> int:
    """Deepest ``[``/``{`` nesting of a JSON text (strings skipped), in one linear pass."""
    depth = deepest = 0
    in_str = escape = False
    for ch in text:
        if in_str:
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _parse_meta_json(text: str, where: str, limits: LoadLimits) -> Any:
    """``json.loads`` with the size and depth checked first; NaN/Infinity refused."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > limits.max_metadata_bytes:
        raise limit_error(
            where, "the metadata size", "max_metadata_bytes", size, limits.max_metadata_bytes,
            CheckpointFailure.METADATA_LIMIT,
        )  # fmt: skip
    depth = _json_depth(text)
    if depth > limits.max_nesting_depth:
        raise limit_error(
            where, "the nesting depth of the metadata JSON", "max_nesting_depth", depth,
            limits.max_nesting_depth, CheckpointFailure.METADATA_LIMIT,
        )  # fmt: skip
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, > 4300-digit integers
        raise CheckpointError(
            f"{where}: metadata is not valid JSON: {str(exc)[:160]}", failure=_META
        ) from exc


def _meta_text(path: Path, header: Mapping[str, str] | None, limits: LoadLimits) -> str:
    text = (header or {}).get(_META_KEY)
    if text is not None:
        if not isinstance(text, str):
            raise CheckpointError(f"{path}: metadata is not a string", failure=_META)
        return text
    side = path.with_suffix(".json")
    if not side.is_file():
        raise CheckpointError(
            f"{path}: no spotlight metadata (neither in the safetensors header nor in {side.name})",
            failure=_META,
        )
    size = side.stat().st_size
    if size > limits.max_metadata_bytes:
        raise limit_error(
            str(side), "the metadata size", "max_metadata_bytes", size,
            limits.max_metadata_bytes, CheckpointFailure.METADATA_LIMIT,
        )  # fmt: skip
    try:
        return side.read_bytes()[: limits.max_metadata_bytes + 1].decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CheckpointError(
            f"{side}: metadata is not UTF-8 ({exc.reason})", failure=_META
        ) from exc


def _meta_from(
    path: Path, header: Mapping[str, str] | None, limits: LoadLimits = DEFAULT_LIMITS
) -> dict[str, Any]:
    meta = _parse_meta_json(_meta_text(path, header, limits), str(path), limits)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        raise CheckpointError(f"{path}: metadata format is not {FORMAT_NAME!r}", failure=_META)
    version = meta.get("format_version", 0)
    if isinstance(version, bool) or not isinstance(version, int) or version < 0:
        raise CheckpointError(
            f"{path}: metadata format_version must be a non-negative integer, got "
            f"{_brief(version, 40)}",
            failure=_META,
        )
    if version > FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: metadata format_version {version if version < 10**12 else '(huge)'} is "
            f"newer than this library's {FORMAT_VERSION}",
            failure=_META,
        )
    task = meta.get("task", "detect")
    if not isinstance(task, str) or len(task) > limits.max_string_length:
        raise CheckpointError(f"{path}: metadata task is not a short string", failure=_META)
    names = meta.get("names")
    if not isinstance(names, list):
        raise CheckpointError(f"{path}: metadata 'names' is not a list", failure=_META)
    if len(names) > limits.max_classes:
        raise limit_error(
            str(path), "the number of class names", "max_classes", len(names),
            limits.max_classes, CheckpointFailure.MODEL_LIMIT,
        )  # fmt: skip
    if not all(isinstance(n, str) for n in names):
        raise CheckpointError(f"{path}: metadata 'names' are not all strings", failure=_META)
    for key, kinds in (("fused", (bool,)), ("imgsz", (int, type(None)))):
        v = meta.get(key)
        if v is not None and (
            not isinstance(v, kinds) or (isinstance(v, bool) and bool not in kinds)
        ):
            raise CheckpointError(
                f"{path}: metadata {key!r} must be {' or '.join(k.__name__ for k in kinds)}, got "
                f"{_brief(v, 40)}",
                failure=_META,
            )
    return meta


def _safetensors_header_size(p: Path, limits: LoadLimits) -> None:
    """Check the 8-byte header length against ``max_header_bytes`` and the file size."""
    size = p.stat().st_size
    with p.open("rb") as fh:
        head = fh.read(8)
    if len(head) < 8:
        raise CheckpointError(
            f"{p}: not a valid safetensors file (shorter than 8 bytes)",
            failure=CheckpointFailure.FORMAT,
        )
    n = int.from_bytes(head, "little")
    if n > limits.max_header_bytes:
        raise limit_error(
            str(p), "the safetensors header size", "max_header_bytes", n,
            limits.max_header_bytes, CheckpointFailure.METADATA_LIMIT,
        )  # fmt: skip
    if 8 + n > size:
        raise CheckpointError(
            f"{p}: not a valid safetensors file (a {n}-byte header in a {size}-byte file)",
            failure=CheckpointFailure.FORMAT,
        )


def load_safetensors(path: str | Path, *, limits: LoadLimits = DEFAULT_LIMITS) -> LoadedCheckpoint:
    """Load the library's own ``.safetensors`` (+ JSON metadata) format.

    The metadata is read from the safetensors header (key ``"spotlight"``), or else from a sidecar
    ``<stem>.json``. The header size, the metadata (size, JSON depth, field types) and the
    described network are checked, and the tensor shapes matched against the network's, before
    any tensor is read.

    Args:
        path: The ``.safetensors`` file.
        limits: Bounds on the header, the metadata and the described network (:class:`LoadLimits`).

    Raises:
        CheckpointError: If the file or its metadata is missing/corrupt, the task is not ``detect``,
            the tensors do not match the described model, or the file is over one of ``limits``.
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"checkpoint not found: {p}", failure=CheckpointFailure.NOT_FOUND)
    with typed_errors(str(p)):
        return _load_safetensors(p, limits)


def _load_safetensors(p: Path, limits: LoadLimits) -> LoadedCheckpoint:
    from safetensors import safe_open

    _safetensors_header_size(p, limits)
    try:
        handle = safe_open(str(p), framework="pt")
    except Exception as exc:  # safetensors raises its own untyped errors
        raise CheckpointError(
            f"{p}: not a valid safetensors file ({str(exc)[:200]})",
            failure=CheckpointFailure.FORMAT,
        ) from exc
    with handle as f:
        try:
            header = f.metadata()
            keys = list(f.keys())
            shapes = {k: tuple(f.get_slice(k).get_shape()) for k in keys}
        except Exception as exc:  # safetensors raises its own untyped errors
            raise CheckpointError(
                f"{p}: not a valid safetensors file ({str(exc)[:200]})",
                failure=CheckpointFailure.FORMAT,
            ) from exc
        meta = _meta_from(p, header, limits)
        task = meta.get("task", "detect")
        if task != "detect":
            raise CheckpointError(
                f"{p}: this checkpoint holds a {task!r} model; only 'detect' is supported",
                failure=CheckpointFailure.WRONG_TASK,
            )
        try:
            cfg = ModelConfig.from_dict(meta.get("model"))  # type: ignore[arg-type]
        except InvalidInputError as exc:
            raise CheckpointError(
                f"{p}: metadata lacks a valid 'model' entry ({exc})", failure=_META
            ) from exc
        names = list(meta["names"])
        fused = bool(meta.get("fused", False))
        # the shapes are matched (and the network's size checked) before any tensor is read
        _match_shapes(cfg, shapes, fused=fused, where=str(p), limits=limits)
        if len(names) != cfg.nc:
            raise CheckpointError(
                f"{p}: {len(names)} names for nc={cfg.nc}", failure=CheckpointFailure.MISMATCH
            )
        try:
            sd = {k: f.get_tensor(k) for k in keys}
        except Exception as exc:  # safetensors raises its own untyped errors
            raise CheckpointError(
                f"{p}: a tensor could not be read ({str(exc)[:200]})",
                failure=CheckpointFailure.CORRUPT,
            ) from exc
    model = _safe_load_state_dict(cfg, sd, fused=fused, where=str(p), limits=limits)
    imgsz = meta.get("imgsz")
    return LoadedCheckpoint(
        model, names, "safetensors", imgsz=int(imgsz) if isinstance(imgsz, int) else None,
        extra={k: v for k, v in meta.items() if k not in {"model", "names"}},
    )  # fmt: skip


def _match_shapes(
    cfg: ModelConfig,
    shapes: Mapping[str, tuple[int, ...]],
    *,
    fused: bool,
    where: str,
    limits: LoadLimits,
) -> None:
    planned = planned_state_dict(cfg, fused=fused, limits=limits, where=where)
    if set(planned) != set(shapes) or any(tuple(planned[k]) != shapes[k] for k in planned):
        missing = [k for k in planned if k not in shapes]
        wrong = [k for k in planned if k in shapes and tuple(planned[k]) != shapes[k]]
        raise CheckpointError(
            f"{where}: weights do not match YOLOv8 ({cfg.scale or 'custom'}, nc={cfg.nc}): "
            f"missing {missing[:4]}, unexpected {[k[:80] for k in shapes if k not in planned][:4]}, "
            f"wrong shapes {wrong[:4]}",
            failure=CheckpointFailure.MISMATCH,
        )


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


def load_checkpoint(path: str | Path, *, limits: LoadLimits = DEFAULT_LIMITS) -> LoadedCheckpoint:
    """Load ``.pt`` (ultralytics or state_dict, restricted unpickler) or ``.safetensors``.

    The format is chosen by content (a zip archive → torch; otherwise safetensors), not by suffix.

    Args:
        path: The checkpoint file.
        limits: What the file may make the loader allocate (:class:`LoadLimits`); the defaults
            fit every real YOLOv8 n–x checkpoint.

    Raises:
        UnsafeCheckpointError: For a pickle global outside the allow-list.
        CheckpointError: For a missing, corrupt or unsupported file, or one over a limit
            (``failure`` is ``ARCHIVE_LIMIT``, ``PICKLE_LIMIT``, ``TENSOR_LIMIT``,
            ``MODEL_LIMIT`` or ``METADATA_LIMIT``; the message names the ``LoadLimits`` field).
            Nothing else: any other error a hostile file provokes is raised as a
            ``CheckpointError``.
    """
    p = Path(path)
    with typed_errors(str(p)):
        if not p.is_file():
            raise CheckpointError(f"checkpoint not found: {p}", failure=CheckpointFailure.NOT_FOUND)
        if zipfile.is_zipfile(p):
            return load_ultralytics_pt(p, limits=limits)
        with p.open("rb") as fh:
            head = fh.read(16)
        if p.suffix == ".safetensors" or (len(head) >= 9 and head[8:9] == b"{"):
            return load_safetensors(p, limits=limits)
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
