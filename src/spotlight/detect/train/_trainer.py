"""The training loop: YOLOv8 recipe (warm-up, cosine/linear LR, EMA, clipping), checkpoints, resume."""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from pydantic import Field, field_validator
from torch import nn

from spotlight._config import FrozenConfig
from spotlight._progress import progress_iter
from spotlight.detect._model import YoloV8
from spotlight.detect.metrics import DetectionMetrics
from spotlight.detect.train._data import AugmentParams, BatchSource, collate
from spotlight.detect.train._dataset import DetectionDataset, load_yolo_dataset
from spotlight.detect.train._loss import DetectionLoss
from spotlight.detect.train._validate import validate_model
from spotlight.errors import InvalidInputError, TrainingError

__all__ = ["TrainConfig", "TrainResult", "TrainingError", "train"]

logger = logging.getLogger(__name__)


class TrainConfig(FrozenConfig):
    """Settings of :func:`train` (the YOLOv8 recipe and its defaults), validated.

    The resume state records it (``state.pt``): resuming with a different config logs a
    warning and goes on with the new one.
    """

    epochs: int = Field(100, ge=1, description="Epochs to train.")
    imgsz: int = Field(
        320, ge=32, description="Square training input side, pixels (a multiple of 32)."
    )
    batch: int = Field(16, ge=1, description="Images per step.")
    lr: float | None = Field(
        None,
        gt=0,
        description="Initial learning rate; None: 0.01 for SGD, 0.002·5/(4+nc) for AdamW.",
    )
    lrf: float = Field(0.01, gt=0, le=1, description="Final LR as a fraction of lr.")
    optimizer: Literal["auto", "SGD", "AdamW"] = Field(
        "auto",
        description="'SGD', 'AdamW' or 'auto' (AdamW below 10 000 iterations, as ultralytics).",
    )
    momentum: float = Field(0.937, ge=0, lt=1, description="SGD momentum / Adam beta1.")
    weight_decay: float = Field(
        5e-4, ge=0, description="L2 decay of conv/linear weights (scaled by batch·accumulate/nbs)."
    )
    warmup_epochs: float = Field(
        3.0, ge=0, description="Linear warm-up length, epochs (at least 100 iterations; 0: none)."
    )
    warmup_bias_lr: float = Field(0.1, ge=0, description="Starting LR of the biases in warm-up.")
    schedule: Literal["cosine", "linear"] = Field(
        "linear", description="'linear' or 'cosine' decay from lr to lr·lrf."
    )
    nbs: int = Field(
        64,
        ge=1,
        description="Nominal batch size: gradients accumulate over round(nbs/batch) steps.",
    )
    ema: bool = Field(
        True, description="Keep an exponential moving average of the weights (saved, validated)."
    )
    ema_decay: float = Field(0.9999, gt=0, lt=1, description="EMA decay.")
    ema_tau: float = Field(2000.0, gt=0, description="EMA ramp time constant, optimizer updates.")
    grad_clip: float | None = Field(10.0, gt=0, description="Max gradient norm; None: no clipping.")
    box: float = Field(7.5, ge=0, description="CIoU box loss gain.")
    cls: float = Field(0.5, ge=0, description="BCE class loss gain.")
    dfl: float = Field(1.5, ge=0, description="Distribution focal loss gain.")
    hsv_h: float = Field(0.015, ge=0, le=1, description="Hue augmentation gain.")
    hsv_s: float = Field(0.7, ge=0, le=1, description="Saturation augmentation gain.")
    hsv_v: float = Field(0.4, ge=0, le=1, description="Value augmentation gain.")
    degrees: float = Field(0.0, ge=0, le=180, description="Rotation range, ± degrees.")
    translate: float = Field(
        0.1, ge=0, le=0.9, description="Translation range, ± fraction of the image size."
    )
    scale: float = Field(0.5, ge=0, lt=1, description="Scale range, 1 ± scale.")
    shear: float = Field(0.0, ge=0, le=45, description="Shear range, ± degrees.")
    fliplr: float = Field(0.5, ge=0, le=1, description="Probability of a left-right flip.")
    mosaic: float = Field(1.0, ge=0, le=1, description="Probability of a 4-image mosaic.")
    zoom: float = Field(
        1.0,
        ge=1.0,
        le=16.0,
        description="Zoom-in augmentation: with probability zoom_prob a non-mosaic item is "
        "scaled by a further log-uniform factor in [1, zoom] around a random object, so objects "
        "appear larger than in any training image (close-ups, large inputs); 1: off.",
    )
    zoom_prob: float = Field(0.5, ge=0, le=1, description="Probability of a zoom-in when zoom > 1.")
    close_mosaic: int = Field(
        10, ge=0, description="Turn mosaic off for the last this-many epochs."
    )
    val_every: int = Field(
        1,
        ge=0,
        description="Validate every this-many epochs (0: never; the last epoch is always "
        "validated when there is a val split).",
    )
    seed: int = Field(
        0,
        description="Seeds torch and the augmentation (epoch e uses default_rng([seed, e]), so "
        "a resumed run sees the same data).",
    )
    single_cls: bool = Field(False, description="Collapse all classes into one.")
    cache: bool = Field(True, description="Keep decoded images in memory.")
    num_threads: int | None = Field(
        None, ge=1, description="torch.set_num_threads for this run (None: unchanged)."
    )
    time_limit_s: float | None = Field(
        None, gt=0, description="Stop after the first epoch that ends past this many seconds."
    )
    max_val_images: int | None = Field(
        None, ge=1, description="Validate on at most this many val images (the first ones)."
    )
    load_size: int | None = Field(
        None,
        ge=32,
        description="Load training images at this long side and train on imgsz crops of them "
        "(native-resolution training: small objects keep their pixels while a step costs what "
        "an imgsz step costs); None: whole images resized to imgsz.",
    )
    val_imgsz: int | None = Field(
        None,
        ge=32,
        description="Validation size, also recorded in the checkpoints as their inference size "
        "(a multiple of 32); None: imgsz. With load_size, usually load_size.",
    )

    @field_validator("imgsz", "val_imgsz")
    @classmethod
    def _stride_multiple(cls, size: int | None) -> int | None:
        if size is not None and size % 32:
            raise ValueError(f"must be a multiple of 32, got {size}")
        return size


_DEFAULT_CONFIG = TrainConfig()  # frozen, so one shared default is safe


@dataclass
class TrainResult:
    """What a run produced.

    Attributes:
        out_dir: The run folder.
        best: Path of ``best.safetensors`` (highest fitness on val; ``last`` when there is no val).
        last: Path of ``last.safetensors`` (EMA weights after the last completed epoch).
        epochs_done: Completed epochs.
        metrics: Validation metrics of the last validated epoch (or None).
        best_fitness: ``0.1·mAP50 + 0.9·mAP50-95`` of ``best``.
        history: One dict per epoch (losses, lr, metrics, seconds).
        seconds: Wall time of this call.
        stopped_early: True when ``time_limit_s`` ended the run before ``epochs``.
    """

    out_dir: Path
    best: Path
    last: Path
    epochs_done: int
    metrics: DetectionMetrics | None
    best_fitness: float
    history: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0
    stopped_early: bool = False


class _EMA:
    """Exponential moving average of weights with YOLOv8's ramp ``d·(1 − e^(−updates/τ))``."""

    def __init__(self, model: YoloV8, decay: float, tau: float, updates: int = 0) -> None:
        import copy

        self.module = copy.deepcopy(model).eval()
        for p in self.module.parameters():
            p.requires_grad_(False)
        self.decay, self.tau, self.updates = decay, tau, updates

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / self.tau))
        msd = model.state_dict()
        for k, v in self.module.state_dict().items():
            if v.dtype.is_floating_point:
                v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
            else:
                v.copy_(msd[k])


def _resolve_data(
    data: str | os.PathLike[str] | Mapping[str, Any], single_cls: bool
) -> tuple[DetectionDataset, DetectionDataset | None]:
    if isinstance(data, Mapping) and isinstance(data.get("train"), DetectionDataset):
        tr = data["train"]
        va = data.get("val")
        return tr, va if isinstance(va, DetectionDataset) else None
    tr = load_yolo_dataset(data, "train", single_cls=single_cls)
    va = None
    cfg: Mapping[str, Any]
    if isinstance(data, Mapping):
        cfg = data
    else:
        import yaml

        cfg = yaml.safe_load(Path(data).read_text(encoding="utf-8"))
    if cfg.get("val"):
        va = load_yolo_dataset(data, "val", single_cls=single_cls)
    return tr, va


def _model_from(model_or_checkpoint: Any, nc: int, names: list[str]) -> tuple[YoloV8, str]:
    """An initialised network with ``nc`` classes and a description of where it came from."""
    from spotlight.detect._model import SCALES, build_model

    if isinstance(model_or_checkpoint, str) and model_or_checkpoint in SCALES:
        return build_model(model_or_checkpoint, nc), f"scratch:{model_or_checkpoint}"
    if isinstance(model_or_checkpoint, YoloV8):
        src: YoloV8 = model_or_checkpoint
        origin = "module"
    elif hasattr(model_or_checkpoint, "model") and isinstance(model_or_checkpoint.model, YoloV8):
        src = model_or_checkpoint.model
        origin = "detector"
    elif isinstance(model_or_checkpoint, (str, os.PathLike)):
        from spotlight.detect._checkpoint import load_checkpoint

        src = load_checkpoint(Path(model_or_checkpoint)).model
        origin = f"checkpoint:{model_or_checkpoint}"
    else:
        raise InvalidInputError(
            "model: expected None, a scale letter ('n', 's', …), a YoloV8 module, a "
            f"detector or a checkpoint path, got {type(model_or_checkpoint).__name__}",
            argument="model",
        )
    if getattr(src, "fused", False):
        raise InvalidInputError(
            "model: the model is fused (BatchNorm folded); train an unfused one",
            argument="model",
        )
    import copy

    if src.nc == nc:
        model = copy.deepcopy(src)
    else:  # new head: transfer every tensor whose shape matches
        cfg = src.config
        from dataclasses import replace

        model = YoloV8(replace(cfg, nc=nc))
        model.initialize_weights()
        own = model.state_dict()
        moved = {k: v for k, v in src.state_dict().items() if k in own and own[k].shape == v.shape}
        model.load_state_dict(moved, strict=False)
        logger.info("transferred %d/%d tensors (nc %d -> %d)", len(moved), len(own), src.nc, nc)
    for p in model.parameters():
        p.requires_grad_(True)
    return model.train(), origin


def _param_groups(
    model: nn.Module,
) -> tuple[list[nn.Parameter], list[nn.Parameter], list[nn.Parameter]]:
    """(weights with decay, BN/norm weights, biases)."""
    g_w, g_bn, g_b = [], [], []
    norm_types = tuple(v for k, v in nn.__dict__.items() if "Norm" in k and isinstance(v, type))
    for mod in model.modules():
        for name, p in mod.named_parameters(recurse=False):
            if not p.requires_grad:
                continue
            if name == "bias":
                g_b.append(p)
            elif isinstance(mod, norm_types):
                g_bn.append(p)
            else:
                g_w.append(p)
    return g_w, g_bn, g_b


def _lr_factor(cfg: TrainConfig, epoch: float) -> float:
    e, E, lrf = epoch, cfg.epochs, cfg.lrf
    if cfg.schedule == "cosine":
        return ((1 - math.cos(e * math.pi / E)) / 2) * (lrf - 1) + 1
    return max(1 - e / E, 0.0) * (1.0 - lrf) + lrf


def _fitness(m: DetectionMetrics | None) -> float:
    return 0.0 if m is None else 0.1 * m.map50 + 0.9 * m.map50_95


def _save(model: YoloV8, names: list[str], path: Path, imgsz: int, info: dict[str, Any]) -> Path:
    from spotlight.detect._checkpoint import save_safetensors

    p = save_safetensors(path, model, names, imgsz=imgsz)
    side = p.with_suffix(".json")
    meta = json.loads(side.read_text(encoding="utf-8")) if side.is_file() else {}
    meta["training"] = info
    side.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return p


def train(
    data: str | os.PathLike[str] | Mapping[str, Any],
    config: TrainConfig = _DEFAULT_CONFIG,
    *,
    model: Any = None,
    out_dir: str | os.PathLike[str] = "runs/train",
    resume: bool = False,
    progress: bool = True,
) -> TrainResult:
    """Train (or fine-tune) a YOLOv8 detector with the YOLOv8 recipe.

    Args:
        data: A YOLO ``data.yaml`` path or mapping (``train`` and optional ``val`` splits), or
            ``{"train": DetectionDataset, "val": DetectionDataset}``.
        config: The recipe: epochs, sizes, optimiser, schedule, EMA, loss gains, augmentation
            (see :class:`TrainConfig`).
        model: What to train: ``None`` or a scale letter (``"n"``, ``"s"``, … → from scratch;
            ``None`` is ``"n"``), a ``YoloV8`` module (e.g.
            ``build_model("n", nc=1, width=0.125)``), a detector with a ``.model``, or a
            checkpoint path (ultralytics ``.pt`` or the library's ``.safetensors``) to
            fine-tune. If its class count differs from the data's, a new head is made and every
            other tensor is transferred.
        out_dir: Run folder: ``last.safetensors``/``best.safetensors`` (+ ``.json``),
            ``state.pt`` (for resuming) and ``history.json``.
        resume: Continue from ``out_dir/state.pt`` (same config; missing file → start anew).
        progress: Show progress bars (batches of each epoch; the description carries the
            previous epoch's loss components).

    Returns:
        :class:`TrainResult`.

    Raises:
        InvalidInputError: For a ``config`` that is not a :class:`TrainConfig`, a ``model``
            of the wrong kind, a ``data`` that points nowhere (with the resolved path) or no
            usable training image (before training starts). Bad settings are rejected earlier,
            by :class:`TrainConfig` (an ``InvalidInputError`` naming the field).
        TrainingError: If the loss becomes NaN/inf; the message names the epoch and step, and the
            last good checkpoint (``last.safetensors`` of the previous epoch) is left in place.

    Examples:
        >>> cfg = TrainConfig(epochs=30, imgsz=320, batch=8)
        >>> cfg.model_copy(update={"seed": 1}).seed
        1
    """
    if not isinstance(config, TrainConfig):
        raise InvalidInputError(
            f"config: expected a TrainConfig, got {type(config).__name__}", argument="config"
        )
    cfg = config
    infer_size = cfg.imgsz if cfg.val_imgsz is None else cfg.val_imgsz
    t_start = time.monotonic()
    train_ds, val_ds = _resolve_data(data, cfg.single_cls)
    if len(train_ds) == 0 or train_ds.n_boxes == 0:
        raise InvalidInputError(
            f"data: no usable training images with boxes ({train_ds.report.summary()})",
            argument="data",
        )
    names = list(train_ds.names)
    nc = len(names)
    if cfg.num_threads is not None:
        torch.set_num_threads(cfg.num_threads)
    torch.manual_seed(cfg.seed)
    net, origin = _model_from("n" if model is None else model, nc, names)
    head = net.head
    crit = DetectionLoss(
        nc,
        net.stride.tolist(),
        reg_max=int(head.reg_max),
        box=cfg.box,
        cls=cfg.cls,
        dfl=cfg.dfl,
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    src = BatchSource(train_ds.samples, cfg.imgsz, cache=cfg.cache, load_size=cfg.load_size)
    val_src = None
    if val_ds is not None and len(val_ds):
        vs = val_ds.samples[: cfg.max_val_images] if cfg.max_val_images else val_ds.samples
        val_src = BatchSource(vs, infer_size, cache=cfg.cache)
    nb = math.ceil(len(src) / cfg.batch)
    accumulate = max(round(cfg.nbs / cfg.batch), 1)
    wd = cfg.weight_decay * cfg.batch * accumulate / cfg.nbs
    iterations = math.ceil(len(src) / max(cfg.batch, cfg.nbs)) * cfg.epochs
    opt_name = cfg.optimizer
    lr0 = cfg.lr
    if opt_name == "auto":
        opt_name = "SGD" if iterations > 10_000 else "AdamW"
    if lr0 is None:
        lr0 = 0.01 if opt_name == "SGD" else round(0.002 * 5 / (4 + nc), 6)
    g_w, g_bn, g_b = _param_groups(net)
    if opt_name == "SGD":
        opt: torch.optim.Optimizer = torch.optim.SGD(
            g_b, lr=lr0, momentum=cfg.momentum, nesterov=True
        )
    else:
        opt = torch.optim.AdamW(g_b, lr=lr0, betas=(cfg.momentum, 0.999), weight_decay=0.0)
    opt.add_param_group({"params": g_w, "weight_decay": wd})
    opt.add_param_group({"params": g_bn, "weight_decay": 0.0})
    for g in opt.param_groups:
        g["initial_lr"] = lr0
    ema_m = _EMA(net, cfg.ema_decay, cfg.ema_tau) if cfg.ema else None

    start_epoch, best_fit, history = 0, -1.0, []
    state_path = out / "state.pt"
    if resume and state_path.is_file():
        st = torch.load(state_path, map_location="cpu", weights_only=True)
        if st.get("config") != cfg.model_dump_json():
            logger.warning("resume: arguments differ from the interrupted run; using the new ones")
        net.load_state_dict(st["model"])
        opt.load_state_dict(st["optimizer"])
        if ema_m is not None and st.get("ema") is not None:
            ema_m.module.load_state_dict(st["ema"])
            ema_m.updates = int(st["ema_updates"])
        start_epoch = int(st["epoch"]) + 1
        best_fit = float(st["best_fitness"])
        history = json.loads(str(st["history"]))
        logger.info("resumed from %s at epoch %d", state_path, start_epoch)
    elif resume:
        logger.info("resume: no %s, starting from scratch", state_path)

    aug = AugmentParams(
        hsv_h=cfg.hsv_h,
        hsv_s=cfg.hsv_s,
        hsv_v=cfg.hsv_v,
        degrees=cfg.degrees,
        translate=cfg.translate,
        scale=cfg.scale,
        shear=cfg.shear,
        fliplr=cfg.fliplr,
        mosaic=cfg.mosaic,
        zoom=cfg.zoom,
        zoom_prob=cfg.zoom_prob,
    )
    n_warm = max(round(cfg.warmup_epochs * nb), 100) if cfg.warmup_epochs > 0 else -1
    info = {
        "origin": origin,
        "config": cfg.model_dump(),
        "optimizer": opt_name,
        "lr0": lr0,
        "n_train": len(src),
        "n_val": len(val_src) if val_src else 0,
        "data": str(data) if not isinstance(data, Mapping) else "<mapping>",
    }
    last_p, best_p = out / "last.safetensors", out / "best.safetensors"
    metrics: DetectionMetrics | None = None
    prev = "-"
    stopped_early = False
    epoch = start_epoch - 1
    for epoch in range(start_epoch, cfg.epochs):
        t_ep = time.monotonic()
        net.train()
        rng = np.random.default_rng([cfg.seed, epoch])
        use_mosaic = epoch < cfg.epochs - cfg.close_mosaic
        perm = rng.permutation(len(src))
        sums = np.zeros(3)
        opt.zero_grad(set_to_none=True)
        last_opt_step = nb * epoch - 1  # the last batch of every epoch steps
        desc = f"epoch {epoch + 1}/{cfg.epochs} (prev {prev})"
        for bi in progress_iter(range(nb), desc=desc, progress=progress):
            ni = bi + nb * epoch
            if ni <= n_warm:
                xi = [0.0, float(n_warm)]
                accumulate = max(1, int(np.interp(ni, xi, [1, cfg.nbs / cfg.batch]).round()))
                for j, g in enumerate(opt.param_groups):
                    start_lr = cfg.warmup_bias_lr if j == 0 else 0.0
                    g["lr"] = float(
                        np.interp(ni, xi, [start_lr, g["initial_lr"] * _lr_factor(cfg, epoch)])
                    )
                    if "momentum" in g:
                        g["momentum"] = float(np.interp(ni, xi, [0.8, cfg.momentum]))
            else:
                for g in opt.param_groups:
                    g["lr"] = g["initial_lr"] * _lr_factor(cfg, epoch)
            idx = perm[bi * cfg.batch : (bi + 1) * cfg.batch]
            items = [src.train_item(int(i), rng, aug, use_mosaic=use_mosaic) for i in idx]
            x, targets = collate(items)
            loss, parts = crit(net(x), targets)
            if not torch.isfinite(loss):
                raise TrainingError(
                    f"loss is {loss.detach().item()} at epoch {epoch + 1}, step {bi + 1} (global step {ni + 1}); "
                    f"training stopped; the last good checkpoint is {last_p if last_p.is_file() else 'none yet'}",
                    epoch=epoch + 1,
                    step=bi + 1,
                    last_checkpoint=last_p if last_p.is_file() else None,
                )
            loss.backward()  # type: ignore[no-untyped-call]
            sums += np.array(parts)
            if ni - last_opt_step >= accumulate or bi == nb - 1:
                if cfg.grad_clip is not None:
                    torch.nn.utils.clip_grad_norm_(net.parameters(), max_norm=cfg.grad_clip)
                opt.step()
                opt.zero_grad(set_to_none=True)
                if ema_m is not None:
                    ema_m.update(net)
                last_opt_step = ni
        mean = sums / nb
        prev = f"box {mean[0]:.3f} cls {mean[1]:.3f} dfl {mean[2]:.3f}"
        final = net if ema_m is None else ema_m.module
        bad = [
            n
            for n, p in final.state_dict().items()
            if p.dtype.is_floating_point and not torch.isfinite(p).all()
        ]
        if bad:
            raise TrainingError(
                f"non-finite weights ({bad[0]}) after epoch {epoch + 1}; training stopped; "
                f"the last good checkpoint is {last_p if last_p.is_file() else 'none yet'}",
                epoch=epoch + 1,
                last_checkpoint=last_p if last_p.is_file() else None,
            )
        last_epoch = epoch == cfg.epochs - 1
        over_time = cfg.time_limit_s is not None and time.monotonic() - t_start > cfg.time_limit_s
        do_val = val_src is not None and (
            (cfg.val_every and (epoch + 1) % cfg.val_every == 0) or last_epoch or over_time
        )
        if do_val and val_src is not None:
            metrics = validate_model(final, val_src, names, batch=cfg.batch, progress=False)
        fit = _fitness(metrics) if do_val else best_fit
        rec: dict[str, Any] = {
            "epoch": epoch + 1,
            "box": float(mean[0]),
            "cls": float(mean[1]),
            "dfl": float(mean[2]),
            "lr": float(opt.param_groups[1]["lr"]),
            "seconds": time.monotonic() - t_ep,
        }
        if do_val and metrics is not None:
            rec.update(
                map50=metrics.map50,
                map50_95=metrics.map50_95,
                precision=metrics.precision,
                recall=metrics.recall,
            )
        history.append(rec)
        logger.info("epoch %d/%d: %s", epoch + 1, cfg.epochs, json.dumps(rec))
        ep_info = {**info, "epoch": epoch + 1, "metrics": rec}
        _save(final, names, last_p, infer_size, ep_info)
        if (do_val and fit >= best_fit) or val_src is None:
            best_fit = max(fit, best_fit)
            _save(final, names, best_p, infer_size, ep_info)
        tmp = state_path.with_suffix(".tmp")
        torch.save(
            {
                "model": net.state_dict(),
                "optimizer": opt.state_dict(),
                "ema": ema_m.module.state_dict() if ema_m is not None else None,
                "ema_updates": ema_m.updates if ema_m is not None else 0,
                "epoch": epoch,
                "best_fitness": best_fit,
                "history": json.dumps(history),
                "config": cfg.model_dump_json(),
            },
            tmp,
        )
        tmp.replace(state_path)
        (out / "history.json").write_text(json.dumps(history, indent=1), encoding="utf-8")
        if over_time and not last_epoch:
            logger.warning("time limit %.0f s reached after epoch %d", cfg.time_limit_s, epoch + 1)
            stopped_early = True
            break
    if not last_p.is_file():
        raise InvalidInputError(
            f"epochs: nothing to do (start epoch {start_epoch} >= epochs {cfg.epochs})",
            argument="epochs",
        )
    return TrainResult(
        out_dir=out,
        best=best_p if best_p.is_file() else last_p,
        last=last_p,
        epochs_done=epoch + 1,
        metrics=metrics,
        best_fitness=best_fit,
        history=history,
        seconds=time.monotonic() - t_start,
        stopped_early=stopped_early,
    )
