"""HardNet (Mishchuk et al. 2017) as a patch network, and as the image-based (dense) teacher of MD-Net.

Both share the official `features` layer list, so a checkpoint in the official layout
(`{"state_dict": {"features.0.weight", "features.1.running_mean", ...}}`) loads into either.
The dense teacher follows the paper's surgery: the final reshape is removed, the last 8x8 convolution is
padded, and the per-patch input normalisation is replaced by a local one (mean/std over the 32x32 window).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, overload

import torch
import torch.nn.functional as F  # noqa: N812 (the PyTorch idiom)
from torch import nn

from mdvio.errors import InputError

PATCH_SIZE = 32
DESCRIPTOR_DIM = 128
DENSE_STRIDE = 4  # two stride-2 convolutions
# Dense cell (i, j) sees the 32x32 window whose top-left pixel is (4i - 12, 4j - 12): the 8x8 conv padded
# (3 before, 4 after) covers stride-4 cells i-3..i+4. So the window centre pixel (the patch "around" it,
# rows c-16..c+15) is 4i + 4.
DENSE_OFFSET_PX = 4
_LAST_CONV = 19
_EPS_STD = 1e-7  # HardNet's input_norm epsilon
_EPS_L2 = 1e-10  # HardNet's L2Norm epsilon


def hardnet_features(dropout: float = 0.3) -> nn.Sequential:
    """HardNet's layers, indexed exactly as the official model (conv at 0, 3, 6, 9, 12, 15, 19)."""
    return nn.Sequential(
        nn.Conv2d(1, 32, kernel_size=3, padding=1, bias=False),
        nn.BatchNorm2d(32, affine=False),
        nn.ReLU(),
        nn.Conv2d(32, 32, kernel_size=3, padding=1, bias=False),
        nn.BatchNorm2d(32, affine=False),
        nn.ReLU(),
        nn.Conv2d(32, 64, kernel_size=3, stride=2, padding=1, bias=False),
        nn.BatchNorm2d(64, affine=False),
        nn.ReLU(),
        nn.Conv2d(64, 64, kernel_size=3, padding=1, bias=False),
        nn.BatchNorm2d(64, affine=False),
        nn.ReLU(),
        nn.Conv2d(64, 128, kernel_size=3, stride=2, padding=1, bias=False),
        nn.BatchNorm2d(128, affine=False),
        nn.ReLU(),
        nn.Conv2d(128, 128, kernel_size=3, padding=1, bias=False),
        nn.BatchNorm2d(128, affine=False),
        nn.ReLU(),
        nn.Dropout(dropout),
        nn.Conv2d(128, 128, kernel_size=8, bias=False),
        nn.BatchNorm2d(128, affine=False),
    )


def l2_normalize(x: torch.Tensor, dim: int = 1) -> torch.Tensor:
    """HardNet's L2Norm: `x / sqrt(sum(x^2) + 1e-10)` along `dim`."""
    return x / torch.sqrt((x * x).sum(dim=dim, keepdim=True) + _EPS_L2)


class HardNetPatch(nn.Module):
    """The original patch HardNet: `(N, 1, 32, 32) -> (N, 128)` unit descriptors.

    Each patch is normalised by its own mean and (unbiased) std, as in the official `input_norm`.
    """

    def __init__(self) -> None:
        super().__init__()
        self.features = hardnet_features()

    @staticmethod
    def input_norm(patches: torch.Tensor) -> torch.Tensor:
        """`(N, 1, 32, 32) -> (N, 1, 32, 32)` zero mean, unit std per patch."""
        flat = patches.reshape(patches.shape[0], -1)
        mean = flat.mean(dim=1).view(-1, 1, 1, 1)
        std = flat.std(dim=1).view(-1, 1, 1, 1) + _EPS_STD
        return (patches - mean) / std

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        """`(N, 1, 32, 32) -> (N, 128)`."""
        x = self.features(self.input_norm(patches))
        return l2_normalize(x.reshape(x.shape[0], -1))


def local_normalize(image: torch.Tensor, window: int = PATCH_SIZE) -> torch.Tensor:
    """Normalise each pixel by the mean and unbiased std of the `window`x`window` box around it.

    The statistics are computed on whole windows only and replicated outwards near the border, so a pixel
    closer than `window/2` to the border uses the nearest window that fits in the image. On an image of
    exactly `window`x`window` pixels this is HardNet's per-patch normalisation.

    Shape: `(B, 1, H, W) -> (B, 1, H, W)`, with `H, W >= window`.
    """
    x = image.double()  # E[x^2] - E[x]^2 cancels badly in float32 on flat regions
    mean = F.avg_pool2d(x, window, stride=1)
    mean_sq = F.avg_pool2d(x * x, window, stride=1)
    n = window * window
    var = (mean_sq - mean * mean).clamp_min(0.0) * (n / (n - 1))
    # Valid output has size H - window + 1; window top-left = clamp(y - window/2, 0, H - window).
    before = window // 2
    after_h = image.shape[-2] - mean.shape[-2] - before
    after_w = image.shape[-1] - mean.shape[-1] - before
    pad = (before, after_w, before, after_h)
    mean = F.pad(mean, pad, mode="replicate")
    std = F.pad(var.sqrt(), pad, mode="replicate") + _EPS_STD
    return ((x - mean) / std).to(image.dtype)


class HardNetDense(nn.Module):
    """The image-based HardNet teacher: one pass gives a dense map of 128-d unit descriptors.

    Shape: `(B, 1, H, W) -> (B, 128, H/4, W/4)`; cell `(i, j)` describes the 32x32 patch centred at pixel
    `(4i + 4, 4j + 4)` (patch rows `4i-12 .. 4i+19`), see `dense_cell_to_pixel`. Sample it at arbitrary pixels
    with `frontend.sampling.sample_descriptors(..., stride=4, offset=4)`.

    Example:
        >>> teacher = HardNetDense().eval()
        >>> teacher(torch.rand(1, 1, 64, 96)).shape
        torch.Size([1, 128, 16, 24])
    """

    def __init__(self, window: int = PATCH_SIZE) -> None:
        super().__init__()
        self.features = hardnet_features()
        self.window = window

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """`(B, 1, H, W) -> (B, 128, H/4, W/4)`, H and W multiples of 4 and at least 32."""
        x = local_normalize(image, self.window)
        for i, layer in enumerate(self.features):
            if i == _LAST_CONV:
                # 'same' padding for the even 8x8 kernel: 3 cells before, 4 after
                x = F.pad(x, (3, 4, 3, 4))
            x = layer(x)
        return l2_normalize(x, dim=1)


def dense_cell_to_pixel(index: torch.Tensor | int) -> torch.Tensor | int:
    """Pixel coordinate (u or v) of the patch centre that dense cell `index` describes: `4 * index + 4`."""
    return DENSE_STRIDE * index + DENSE_OFFSET_PX


def save_official_checkpoint(path: str | Path, net: HardNetPatch | HardNetDense, epoch: int = 0) -> Path:
    """Write `net` as the official HardNet training script does: `{"epoch": .., "state_dict": ..}`."""
    path = Path(path)
    torch.save({"epoch": epoch, "state_dict": net.state_dict()}, path)
    return path


def _official_state_dict(ckpt: object, path: Path) -> dict[str, torch.Tensor]:
    """The `features.*` tensors of an official checkpoint, a bare state dict, or a DataParallel one."""
    state = ckpt.get("state_dict", ckpt) if isinstance(ckpt, dict) else None
    if not isinstance(state, dict):
        raise InputError(f"{path}: not a HardNet checkpoint (no state_dict)")
    state = {k.removeprefix("module."): v for k, v in state.items()}
    if not any(k.startswith("features.") for k in state):
        raise InputError(f"{path}: not a HardNet checkpoint (no features.<i>.* keys)")
    return {k: v for k, v in state.items() if k.startswith("features.")}


@overload
def load_hardnet(path: str | Path, dense: Literal[True] = True) -> HardNetDense: ...
@overload
def load_hardnet(path: str | Path, dense: Literal[False]) -> HardNetPatch: ...
@overload
def load_hardnet(path: str | Path, dense: bool) -> HardNetDense | HardNetPatch: ...
def load_hardnet(path: str | Path, dense: bool = True) -> HardNetDense | HardNetPatch:
    """A HardNet (dense teacher by default, or the patch network) in eval mode from an official checkpoint.

    Raises:
        InputError: when the file is missing, unreadable, or its tensors do not fit HardNet's layers.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: HardNet checkpoint not found")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # truncated or foreign file
        raise InputError(f"{path}: cannot read HardNet checkpoint ({err})") from err
    net = HardNetDense() if dense else HardNetPatch()
    try:
        net.load_state_dict(_official_state_dict(ckpt, path), strict=True)
    except RuntimeError as err:
        raise InputError(f"{path}: tensors do not fit HardNet's layers ({err})") from err
    return net.eval()
