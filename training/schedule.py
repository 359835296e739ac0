"""The paper's optimiser and learning-rate schedule: Adam, l_e = l_0 * b^(e/E), weight decay."""

from __future__ import annotations

import torch


def learning_rate(epoch: int, lr0: float, decay_base: float, epochs: int) -> float:
    """l_e = l_0 * b^(e/E) for epoch `e` (0-based) of `E`."""
    return lr0 * decay_base ** (epoch / max(epochs, 1))


def make_optimizer(params, lr0: float, weight_decay: float) -> torch.optim.Adam:
    """Adam at `lr0` with L2 weight decay (the paper's 1e-6)."""
    return torch.optim.Adam(params, lr=lr0, weight_decay=weight_decay)


def set_lr(optimizer: torch.optim.Optimizer, lr: float) -> None:
    """Set every parameter group's learning rate."""
    for group in optimizer.param_groups:
        group["lr"] = lr


def set_epoch_lr(optimizer: torch.optim.Optimizer, epoch: int, lr0: float, decay_base: float, epochs: int) -> float:
    """Set every parameter group to the epoch's learning rate; returns it."""
    lr = learning_rate(epoch, lr0, decay_base, epochs)
    for group in optimizer.param_groups:
        group["lr"] = lr
    return lr
