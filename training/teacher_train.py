"""Training the HardNet teacher on mined patch pairs with HardNet's hardest-in-batch triplet margin loss
(Mishchuk et al. 2017), saved in the official checkpoint layout so `training.hardnet.load_hardnet` reads it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mdvio.training.config import TeacherConfig
from mdvio.training.hardnet import HardNetPatch, save_official_checkpoint
from mdvio.training.patches import mine_pairs
from mdvio.training.real_patches import mine_real_pairs

_SAME_PATCH_DIST = 0.008  # HardNet: negatives this close are duplicates of the anchor, not negatives


def hardest_in_batch_loss(anchor: torch.Tensor, positive: torch.Tensor, margin: float = 1.0) -> torch.Tensor:
    """HardNet's loss: mean over i of max(0, margin + d(a_i, p_i) - min_{j != i} min(d(a_i, p_j), d(a_j, p_i))).

    Shape: `(N, D)`, `(N, D)` unit rows -> scalar.
    """
    dist = torch.cdist(anchor, positive)
    pos = dist.diagonal()
    eye = torch.eye(len(dist), dtype=torch.bool, device=dist.device)
    neg = dist.masked_fill(eye | (dist < _SAME_PATCH_DIST), float("inf"))
    hardest = torch.minimum(neg.min(dim=1).values, neg.min(dim=0).values)
    return torch.clamp(margin + pos - hardest, min=0.0).mean()


def patch_tensor(patches: np.ndarray) -> torch.Tensor:
    """`(N, 32, 32)` uint8 -> `(N, 1, 32, 32)` float32 in [0, 1]."""
    return torch.from_numpy(patches.astype(np.float32) / 255.0)[:, None]


@torch.no_grad()
def pair_accuracy(net: HardNetPatch, pairs: np.ndarray, group: int = 256) -> float:
    """Fraction of anchors whose nearest positive (within groups of `group` pairs) is its own: a held-out
    retrieval score in [0, 1] (chance = 1/group)."""
    net.eval()
    hits, total = 0, 0
    for start in range(0, len(pairs) - 1, group):
        chunk = pairs[start : start + group]
        a, p = net(patch_tensor(chunk[:, 0])), net(patch_tensor(chunk[:, 1]))
        hits += int((torch.cdist(a, p).argmin(dim=1) == torch.arange(len(chunk))).sum())
        total += len(chunk)
    return hits / max(total, 1)


def _progress(step: int, cfg: TeacherConfig, elapsed_s: float) -> float:
    """How far along the schedule is, in [0, 1]: by steps, or by wall clock when a cap is set and nearer."""
    frac = step / cfg.steps
    if cfg.max_minutes is not None:
        frac = max(frac, elapsed_s / max(60.0 * cfg.max_minutes, 1e-9))
    return frac


@dataclass
class TeacherResult:
    """The trained network, the losses per step, held-out retrieval accuracy before/after, and wall time."""

    net: HardNetPatch
    losses: list[float]
    heldout_accuracy_init: float
    heldout_accuracy: float
    n_train_pairs: int
    wall_s: float


def train_teacher(
    cfg: TeacherConfig, scale: float, out_path: str | Path | None = None, device: str = "cpu", progress: bool = True
) -> TeacherResult:
    """Mine pairs at network resolution `scale` (synthetic view pairs, and homographic pairs of real frames
    when `cfg.real_folders` are given), train HardNet for `cfg.steps` steps, save (official layout)."""
    t0 = time.perf_counter()
    mine = (cfg.views_per_sequence, cfg.pairs_per_view, cfg.seed, scale, cfg.max_rot_deg, cfg.max_trans_m)
    warp = (cfg.warp_rot_deg, cfg.warp_log2_scale)
    train = mine_pairs(cfg.sequences, *mine, warp)
    if cfg.real_folders and cfg.real_views_per_folder > 0:
        real = (cfg.real_views_per_folder, cfg.real_pairs_per_view, cfg.seed, scale, cfg.real_warp)
        train = np.concatenate([train, mine_real_pairs(cfg.real_folders, *real)])
    heldout = mine_pairs(cfg.heldout_sequences, *mine, warp)
    torch.manual_seed(cfg.seed)
    net = HardNetPatch().to(device)
    acc0 = pair_accuracy(net, heldout)
    optimizer = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng([cfg.seed, 11])
    losses = []
    t_train = time.perf_counter()
    bar = tqdm(range(cfg.steps), desc="teacher", disable=not progress)
    for step in bar:
        progress_frac = _progress(step, cfg, time.perf_counter() - t_train)
        if progress_frac >= 1.0:
            break
        for group in optimizer.param_groups:  # HardNet's linear decay to zero
            group["lr"] = cfg.lr * (1.0 - progress_frac)
        net.train()
        batch = train[rng.choice(len(train), min(cfg.batch_size, len(train)), replace=False)]
        swap = rng.random(len(batch)) < 0.5  # either view may be the anchor
        batch[swap] = batch[swap][:, ::-1]
        a = net(patch_tensor(batch[:, 0]).to(device))
        p = net(patch_tensor(batch[:, 1]).to(device))
        loss = hardest_in_batch_loss(a, p, cfg.margin)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
        bar.set_postfix(loss=f"{losses[-1]:.3f}")
    net = net.cpu().eval()
    if out_path is not None:
        Path(out_path).parent.mkdir(parents=True, exist_ok=True)
        save_official_checkpoint(out_path, net, epoch=len(losses))
    return TeacherResult(net, losses, acc0, pair_accuracy(net, heldout), len(train), time.perf_counter() - t0)
