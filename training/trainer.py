"""The MD-Net training loop: seeded, checkpointed every epoch, resumable bit-for-bit, with a progress bar.

Every epoch draws its batches from its own generator `default_rng([seed, epoch])`, so a run resumed from the
checkpoint of epoch e replays epochs e+1.. exactly as an uninterrupted run would. Data-parallel (`torchrun`, see
`training.distributed`), each process trains its shard of the same global batches; rank 0 writes.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mdvio.errors import InputError
from mdvio.frontend.mdnet import PRESETS, MDNet
from mdvio.training.config import TrainConfig
from mdvio.training.data import PreparedSet, sample_batch
from mdvio.training.distributed import (
    Rank,
    check_batch,
    current,
    from_main,
    mean_of_floats,
    shard_pixel_count,
    with_global_batchnorm,
)
from mdvio.training.losses import class_weights, multitask_loss
from mdvio.training.schedule import make_optimizer, set_lr

CHECKPOINT_NAME = "checkpoint.pt"


@dataclass
class TrainResult:
    """What a training run did: per-epoch mean losses, epochs run, wall time, and whether the cap stopped it."""

    net: MDNet
    history: list[dict] = field(default_factory=list)
    epochs_done: int = 0
    wall_s: float = 0.0
    stopped_by_time: bool = False
    weights: list[float] | None = None


class _Logits(torch.nn.Module):
    """MD-Net's training pass as `forward` (what DistributedDataParallel wraps): logits and descriptors."""

    def __init__(self, net: MDNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`MDNet.forward_logits`."""
        return self.net.forward_logits(image)


def seed_everything(seed: int) -> None:
    """Seed torch (model init) and ask for deterministic kernels."""
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True, warn_only=True)


def _save_checkpoint(path: Path, net, optimizer, epoch: int, history: list, weights, cfg: TrainConfig) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(
        {
            "epoch": epoch,
            "model": net.state_dict(),
            "optimizer": optimizer.state_dict(),
            "history": history,
            "weights": weights,
            "config": asdict(cfg),
        },
        tmp,
    )
    tmp.replace(path)  # never leave a half-written checkpoint behind


def _load_checkpoint(path: Path, net, optimizer) -> tuple[int, list]:
    if not path.is_file():
        raise InputError(f"{path}: no checkpoint to resume from")
    ckpt = torch.load(path, map_location="cpu", weights_only=False)
    net.load_state_dict(ckpt["model"])
    optimizer.load_state_dict(ckpt["optimizer"])
    return int(ckpt["epoch"]), list(ckpt["history"])


def _run_epoch(net, optimizer, data, cfg: TrainConfig, epoch: int, weights, device, progress: bool, rank: Rank) -> dict:
    rng = np.random.default_rng([cfg.seed, epoch])
    net.train()
    sums: dict[str, float] = {}
    bar = tqdm(range(cfg.batches_per_epoch), desc=f"epoch {epoch + 1}/{cfg.epochs}", disable=not progress)
    t0 = time.perf_counter()
    for step in bar:
        # every process draws the whole global batch (the one random stream) and trains its shard of it
        images, labels, targets = (rank.shard(t) for t in sample_batch(data, rng, cfg.batch_size, cfg.crop_hw))
        labels = labels.to(device)
        logits, desc = net(images.to(device))
        loss, parts = multitask_loss(
            logits,
            desc,
            labels,
            targets.to(device),
            weights,
            cfg.lambda_motion,
            cfg.lambda_desc,
            shard_pixel_count(labels, rank),
        )
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        parts = mean_of_floats(parts, rank)
        for k, v in parts.items():
            sums[k] = sums.get(k, 0.0) + v
        if step == 0:
            first = parts["loss"]
        rate = (step + 1) * cfg.batch_size / (time.perf_counter() - t0)
        bar.set_postfix(loss=f"{parts['loss']:.4f}", img_s=f"{rate:.1f}")
    return {k: v / cfg.batches_per_epoch for k, v in sums.items()} | {"first_batch_loss": first}


def _progress(epoch: int, cfg: TrainConfig, elapsed_s: float) -> float:
    """e/E of the schedule, or the used share of the wall-clock cap when one is set and further along, so a
    capped run still decays its learning rate to l_0 b and ends cleanly (its epochs then depend on speed)."""
    frac = epoch / cfg.epochs
    if cfg.max_minutes is not None:
        frac = max(frac, elapsed_s / max(60.0 * cfg.max_minutes, 1e-9))
    return frac


def train_student(
    cfg: TrainConfig,
    data: PreparedSet,
    out_dir: str | Path,
    device: str = "cpu",
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    rank: Rank | None = None,
) -> TrainResult:
    """Train MD-Net of preset `cfg.preset` on `data` (teacher targets included) following the paper.

    A checkpoint `out_dir/checkpoint.pt` is written after every epoch; `resume` continues from it;
    `stop_after` ends the run after that many epochs of the schedule (to split a run across sessions).
    With `cfg.max_minutes` the schedule runs on the wall clock: l_e = l_0 b^max(e/E, t/T), stopping at 1.
    In a process group (`rank`, default: the initialised one) the model is DistributedDataParallel, BatchNorm takes
    the global batch's statistics, and only rank 0 writes the checkpoint and shows progress.
    """
    out_dir = Path(out_dir)
    rank = rank or current()
    check_batch(cfg.batch_size, rank)
    if rank.is_main:
        out_dir.mkdir(parents=True, exist_ok=True)
    progress = progress and rank.is_main
    seed_everything(cfg.seed)
    net = MDNet(PRESETS[cfg.preset]).to(device)
    model: torch.nn.Module = _Logits(net)
    if rank.world > 1:
        from torch.nn.parallel import DistributedDataParallel

        with_global_batchnorm(net)
        ids = [torch.device(device).index] if str(device).startswith("cuda") else None
        model = DistributedDataParallel(model, device_ids=ids)
    optimizer = make_optimizer(net.parameters(), cfg.lr0, cfg.weight_decay)
    counts = torch.from_numpy(data.class_counts())
    unit_mean = cfg.reweight_scale == "unit-mean"
    weights = class_weights(counts, unit_mean, cfg.reweight_power).to(device) if cfg.reweight else None
    start = 0
    history: list[dict] = []
    ckpt_path = out_dir / CHECKPOINT_NAME
    if resume:
        start, history = _load_checkpoint(ckpt_path, net, optimizer)
    t_start = time.perf_counter()
    result = TrainResult(net, history, start, weights=None if weights is None else weights.tolist())
    for epoch in range(start, cfg.epochs):
        t_epoch = time.perf_counter()
        progress_frac = _progress(epoch, cfg, from_main(t_epoch - t_start, rank))  # one clock: all stop together
        if progress_frac >= 1.0:
            result.stopped_by_time = True
            break
        lr = cfg.lr0 * cfg.lr_decay_base**progress_frac
        set_lr(optimizer, lr)
        stats = _run_epoch(model, optimizer, data, cfg, epoch, weights, device, progress, rank)
        history.append(dict(stats, epoch=epoch + 1, lr=lr, seconds=time.perf_counter() - t_epoch))
        if rank.is_main:
            _save_checkpoint(ckpt_path, net, optimizer, epoch + 1, history, result.weights, cfg)
        result.epochs_done = epoch + 1
        if stop_after is not None and epoch + 1 >= stop_after:
            break
    result.wall_s = time.perf_counter() - t_start
    net.eval()
    return result
