"""Data-parallel training over processes (`torchrun`, one process per GPU; gloo on CPU): who this process is, the
batch statistics and loss normalisers taken over the whole global batch, and the shard of it this process trains.

Each process draws the same global batch from the same seeded generator and keeps its contiguous shard, so the
random stream is the single-process one: N processes with the global batch B give one process's loss curve (to
float rounding), and a resumed run replays its epochs exactly as before.
"""

from __future__ import annotations

import contextlib
import datetime
import os
from collections.abc import Iterator
from dataclasses import dataclass

import torch
import torch.distributed as dist
from torch import nn

from mdvio.errors import InputError
from mdvio.training.losses import IGNORE_INDEX

_WAIT_HOURS = 12


@dataclass(frozen=True)
class Rank:
    """This process's place in the run: its rank among `world` processes (0 of 1 when not distributed)."""

    rank: int = 0
    world: int = 1

    @property
    def is_main(self) -> bool:
        """Rank 0: the process that writes checkpoints, logs and reports."""
        return self.rank == 0

    def shard(self, batch: torch.Tensor) -> torch.Tensor:
        """This process's contiguous share of a global batch (dim 0)."""
        if self.world == 1:
            return batch
        per = batch.shape[0] // self.world
        return batch[self.rank * per : (self.rank + 1) * per]


def current() -> Rank:
    """The rank of this process in the initialised process group, else 0 of 1."""
    if dist.is_available() and dist.is_initialized():
        return Rank(dist.get_rank(), dist.get_world_size())
    return Rank()


def init_from_environment(device: str) -> tuple[Rank, str]:
    """Join the process group `torchrun` describes in the environment (WORLD_SIZE, RANK, LOCAL_RANK, MASTER_*):
    nccl on GPUs, each process its own, gloo on CPU. Without WORLD_SIZE > 1: rank 0 of 1 on `device`."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return Rank(), device
    if device == "cuda":
        local = int(os.environ.get("LOCAL_RANK", "0"))
        if local >= torch.cuda.device_count():
            raise InputError(f"local rank {local}: only {torch.cuda.device_count()} GPUs here (one process per GPU)")
        torch.cuda.set_device(local)
        device = f"cuda:{local}"
    if not dist.is_initialized():
        # the others wait while rank 0 trains the teacher and prepares the data: longer than the default 30 min
        timeout = datetime.timedelta(hours=_WAIT_HOURS)
        dist.init_process_group("nccl" if device.startswith("cuda") else "gloo", timeout=timeout)
    return current(), device


def finish() -> None:
    """Leave the process group, if this process is in one."""
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


@contextlib.contextmanager
def wait_for_main(rank: Rank) -> Iterator[None]:
    """Run the block in rank 0 first, then in the others (which then find what rank 0 wrote, e.g. caches)."""
    if rank.world > 1 and not rank.is_main:
        dist.barrier()
    yield
    if rank.world > 1 and rank.is_main:
        dist.barrier()


def check_batch(batch_size: int, rank: Rank) -> None:
    """The global batch must split evenly: every process trains the same number of images."""
    if batch_size % rank.world:
        raise InputError(f"batch size {batch_size} does not split over {rank.world} processes evenly")


def global_sum(value: torch.Tensor) -> torch.Tensor:
    """Sum of `value` over all processes, differentiable (each process gets the gradient of the whole sum)."""
    if not (dist.is_available() and dist.is_initialized()) or dist.get_world_size() == 1:
        return value
    return _SumOverProcesses.apply(value)


class _SumOverProcesses(torch.autograd.Function):
    """All-reduce (sum) with its gradient: the sum of every process's upstream gradient (as SyncBatchNorm's)."""

    @staticmethod
    def forward(ctx, value: torch.Tensor) -> torch.Tensor:
        out = value.clone()
        dist.all_reduce(out)
        return out

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        grad = grad.clone()
        dist.all_reduce(grad)
        return grad


def shard_pixel_count(labels: torch.Tensor, rank: Rank) -> torch.Tensor | None:
    """This shard's share of the global batch's labelled pixels (the motion loss's divisor, so that the mean of the
    processes' losses is the global batch's), or None in a single process (the batch's own count)."""
    if rank.world == 1:
        return None
    count = (labels != IGNORE_INDEX).sum().to(torch.float64)
    dist.all_reduce(count)
    return (count / rank.world).clamp_min(1.0 / rank.world).to(torch.float32)


def from_main(value: float, rank: Rank) -> float:
    """Rank 0's `value` in every process (decisions all processes must take alike: the wall-clock cap)."""
    if rank.world == 1:
        return value
    t = torch.tensor([value], dtype=torch.float64)
    dist.broadcast(t, 0)
    return float(t.item())


def mean_of_floats(values: dict[str, float], rank: Rank) -> dict[str, float]:
    """Each value averaged over the processes (their losses of equal shards: the global batch's)."""
    if rank.world == 1:
        return values
    keys = sorted(values)
    t = torch.tensor([values[k] for k in keys], dtype=torch.float64)
    dist.all_reduce(t)
    return {k: float(v) / rank.world for k, v in zip(keys, t.tolist(), strict=True)}


class GlobalBatchNorm2d(nn.BatchNorm2d):
    """BatchNorm2d whose training statistics are those of the whole global batch over all processes (torch's
    SyncBatchNorm runs on GPUs only); a plain BatchNorm2d in eval mode or in a single process."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise by the global batch's per-channel mean and variance, updating the running ones."""
        if not self.training or current().world == 1:
            return super().forward(x)
        c = x.shape[1]
        count = torch.tensor([x.numel() / c], dtype=x.dtype, device=x.device)
        stats = global_sum(torch.cat([x.sum((0, 2, 3)), (x * x).sum((0, 2, 3)), count]))
        n = stats[-1]
        mean = stats[:c] / n
        var = stats[c : 2 * c] / n - mean * mean
        tracked = self.num_batches_tracked
        if self.running_mean is not None and self.running_var is not None and tracked is not None:
            with torch.no_grad():
                tracked.add_(1)
                m = self.momentum if self.momentum is not None else 1.0 / float(tracked)
                self.running_mean.mul_(1 - m).add_(m * mean.detach())
                self.running_var.mul_(1 - m).add_(m * var.detach() * n / (n - 1))  # unbiased, as BatchNorm2d
        y = (x - mean[None, :, None, None]) * torch.rsqrt(var[None, :, None, None] + self.eps)
        if self.affine:
            y = y * self.weight[None, :, None, None] + self.bias[None, :, None, None]
        return y


def with_global_batchnorm(net: nn.Module) -> nn.Module:
    """`net` with each BatchNorm2d replaced (in place) by a GlobalBatchNorm2d holding the same parameters and
    statistics (the state dict keys stay the same, so checkpoints load either way)."""
    for name, child in net.named_children():
        if type(child) is nn.BatchNorm2d:
            new = GlobalBatchNorm2d(child.num_features, child.eps, child.momentum, child.affine)
            new.load_state_dict(child.state_dict())
            new.to(next(child.parameters()).device if child.affine else "cpu")
            setattr(net, name, new)
        else:
            with_global_batchnorm(child)
    return net
