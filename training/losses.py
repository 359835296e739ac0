"""MD-Net's multi-task loss (paper eqs. for L_M re-weighted, L_D, and L = lambda_M L_M + lambda_D L_D)."""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812 (the PyTorch idiom)

from mdvio.classes import NUM_CLASSES

IGNORE_INDEX = 255


def class_counts(labels: torch.Tensor, num_classes: int = NUM_CLASSES) -> torch.Tensor:
    """Pixels per class id in `labels` (any shape, void 255 skipped): `(num_classes,)` int64."""
    flat = labels.reshape(-1).long()
    return torch.bincount(flat[flat < num_classes], minlength=num_classes)


def class_weights(counts: torch.Tensor, unit_mean: bool = False, power: float = 1.0) -> torch.Tensor:
    """The paper's w_j = (1/N_j) / sum_k (1/N_k) from class sizes `(C,)`; a class never seen gets weight 0.

    These weights sum to 1, so with L_M's per-pixel mean they also shrink L_M (to C / sum_k (N / N_k) of the plain
    loss) against L_D. `unit_mean` scales them to a mean of 1 over the counted pixels: the same class balance at
    the plain loss's scale, which separates the two effects in the Table II ablation (train_reweight_ablation.py).
    `power` p gives w_j = N_j^-p / sum_k N_k^-p: 1 is the paper's, 0.5 its square root (half its log prior), 0 none.

    Example:
        >>> class_weights(torch.tensor([1, 1, 2]))
        tensor([0.4000, 0.4000, 0.2000])
        >>> class_weights(torch.tensor([1, 1, 2]), unit_mean=True)
        tensor([1.3333, 1.3333, 0.6667])
        >>> class_weights(torch.tensor([1, 1, 4]), power=0.5)
        tensor([0.4000, 0.4000, 0.2000])
    """
    counts = counts.double()
    inv = torch.where(counts > 0, counts.clamp_min(1.0) ** -power, torch.zeros_like(counts))
    if inv.sum() == 0:
        raise ValueError("class_weights: every class count is zero")
    weights = inv / inv.sum()
    if unit_mean:
        weights = weights * counts.sum() / (weights * counts).sum()
    return weights.float()


def upsample_logits(logits: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear (centre-aligned, as `frontend.sampling`) up-sampling of cell logits to pixel resolution.

    Shape: `(B, C, h, w) -> (B, C, H, W)`.
    """
    return F.interpolate(logits, size=size, mode="bilinear", align_corners=False)


def motion_loss(
    logits: torch.Tensor, labels: torch.Tensor, weights: torch.Tensor | None, pixels: torch.Tensor | None = None
) -> torch.Tensor:
    """L_M = -(1/N) sum_i w_{y_i} log p_{i, y_i} over the N labelled pixels (void ignored).

    `weights` None is the plain cross-entropy (every w_j = 1, the paper's "w/o re-weighting" row). `pixels`: the N
    to divide by instead of this batch's own count (a shard of a global batch divides by its share of the global N).

    Shape: logits `(B, 3, h, w)` (cells), labels `(B, H, W)` int64 (pixels) -> scalar.
    """
    if logits.shape[-2:] != labels.shape[-2:]:
        logits = upsample_logits(logits, (labels.shape[-2], labels.shape[-1]))
    per_pixel = F.cross_entropy(logits, labels, reduction="none", ignore_index=IGNORE_INDEX)
    valid = labels != IGNORE_INDEX
    if weights is not None:
        per_pixel = per_pixel * weights.to(logits)[labels.clamp_max(NUM_CLASSES - 1)]
    # divide by the pixel count, not the weight sum: the paper's sum form, per pixel
    n = valid.sum().clamp_min(1) if pixels is None else pixels
    return per_pixel[valid].sum() / n


def descriptor_loss(student: torch.Tensor, teacher: torch.Tensor) -> torch.Tensor:
    """L_D = (1/N) sum_i (1/K) sum_k (d_ik - d^_ik)^2 over the N cells, K = 128.

    Shape: `(B, K, h, w)`, `(B, K, h, w)` -> scalar.
    """
    if student.shape != teacher.shape:  # mse_loss would broadcast, silently
        raise ValueError(f"descriptor_loss: student {tuple(student.shape)} vs teacher {tuple(teacher.shape)}")
    return F.mse_loss(student, teacher.to(student.dtype))


def multitask_loss(
    logits: torch.Tensor,
    student_desc: torch.Tensor,
    labels: torch.Tensor,
    teacher_desc: torch.Tensor,
    weights: torch.Tensor | None,
    lambda_motion: float = 1.0,
    lambda_desc: float = 1.0,
    motion_pixels: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """L = lambda_M L_M + lambda_D L_D; returns the total and its parts as floats (for logging).
    `motion_pixels`: L_M's divisor when it is not this batch's own pixel count (see `motion_loss`)."""
    l_m = motion_loss(logits, labels, weights, motion_pixels)
    l_d = descriptor_loss(student_desc, teacher_desc)
    total = lambda_motion * l_m + lambda_desc * l_d
    return total, {"loss": float(total.detach()), "motion": float(l_m.detach()), "desc": float(l_d.detach())}
