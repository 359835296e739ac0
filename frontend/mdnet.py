"""MD-Net: a SuperPoint backbone with a motion-attribute head and a descriptor head (the paper's Fig. 2).

Class order of the motion head follows the project's class ids: 0 unstable, 1 moving, 2 static.
"""

from __future__ import annotations

import copy
from dataclasses import asdict

import torch
import torch.nn.functional as F  # noqa: N812 (the PyTorch idiom)
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from mdvio.classes import NUM_CLASSES
from mdvio.frontend.mdnet_presets import PRESETS, MDNetConfig

DESCRIPTOR_DIM = 128  # fixed: the student must match the HardNet teacher's 128-d output


def conv_bn_relu(c_in: int, c_out: int, kernel: int = 3) -> nn.Sequential:
    """Conv (no bias: BatchNorm follows) + BatchNorm + ReLU, 'same' padding."""
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, kernel, padding=kernel // 2, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class Backbone(nn.Module):
    """SuperPoint's encoder N_B: conv3x3 64,64 | pool | 64,64 | pool | 128,128 | pool | 128,128.

    Shape: `(B, 1, H, W) -> (B, C, H/8, W/8)` with `C = 128 * width`.
    """

    def __init__(self, config: MDNetConfig) -> None:
        super().__init__()
        c_stem, c64, c128 = config.stem_channels(), config.channels(64), config.channels(128)
        self.out_channels = c128
        self.layers = nn.Sequential(
            conv_bn_relu(1, c_stem),
            conv_bn_relu(c_stem, c_stem),
            nn.MaxPool2d(2, 2),
            conv_bn_relu(c_stem, c64),
            conv_bn_relu(c64, c64),
            nn.MaxPool2d(2, 2),
            conv_bn_relu(c64, c128),
            conv_bn_relu(c128, c128),
            nn.MaxPool2d(2, 2),
            conv_bn_relu(c128, c128),
            conv_bn_relu(c128, c128),
        )

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """`(B, 1, H, W) -> (B, C, H/8, W/8)`."""
        return self.layers(image)


class ResidualDilated(nn.Module):
    """`x + ReLU(BN(conv3x3 dilated(x)))`: widens the receptive field by `2 dilation` cells, same shape out."""

    def __init__(self, channels: int, dilation: int) -> None:
        super().__init__()
        self.layers = nn.Sequential(
            nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation, bias=False),
            nn.BatchNorm2d(channels),
            nn.ReLU(inplace=True),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """`(B, C, h, w) -> (B, C, h, w)`."""
        return x + self.layers(x)


class MotionHead(nn.Module):
    """N_M: [residual dilated context convs], conv3x3 256 + BN + ReLU, conv1x1 3; `(B, C, h, w) -> (B, 3, h, w)`
    logits (softmax is applied by MDNet)."""

    def __init__(self, c_in: int, config: MDNetConfig) -> None:
        super().__init__()
        c256 = config.channels(256)
        self.context = nn.Sequential(*(ResidualDilated(c_in, d) for d in config.motion_dilations))
        self.layers = nn.Sequential(conv_bn_relu(c_in, c256), nn.Conv2d(c256, NUM_CLASSES, 1))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """`(B, C, h, w) -> (B, 3, h, w)` logits."""
        return self.layers(self.context(features))


class DescriptorHead(nn.Module):
    """N_D: conv3x3 256 + BN + ReLU, conv1x1 128 u^2, pixel shuffle by u (`desc_upsample`), L2-normalised over
    channels; `(B, C, h, w) -> (B, 128, u h, u w)`."""

    def __init__(self, c_in: int, config: MDNetConfig) -> None:
        super().__init__()
        c256, u = config.channels(256), config.desc_upsample
        self.layers = nn.Sequential(conv_bn_relu(c_in, c256), nn.Conv2d(c256, DESCRIPTOR_DIM * u * u, 1))
        self.shuffle = nn.PixelShuffle(u)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """`(B, C, h, w) -> (B, 128, u h, u w)`, unit norm along dim 1."""
        return F.normalize(self.shuffle(self.layers(features)), p=2, dim=1)


class MDNet(nn.Module):
    """Motion attribute + descriptor network.

    Shape: `(B, 1, H, W) -> (B, 3, H/8, W/8), (B, 128, H/s, W/s)` for an image already at network resolution,
    `s = config.desc_stride` (8, or 4 for the cpu-fine preset);
    `forward` returns softmax probabilities (order: unstable, moving, static) and unit descriptors,
    `forward_logits` the raw motion logits (for the cross-entropy loss) and the descriptors.
    `input_scale` is applied by the caller (`frontend.classifiers.MDNetClassifier`), not here, so training sees
    the same tensor sizes it feeds in.

    Example:
        >>> net = MDNet(PRESETS["cpu-fine"]).eval()
        >>> probs, desc = net(torch.rand(1, 1, 240, 376))
        >>> probs.shape, desc.shape
        (torch.Size([1, 3, 30, 47]), torch.Size([1, 128, 60, 94]))
    """

    def __init__(self, config: MDNetConfig | None = None) -> None:
        super().__init__()
        self.config = config or PRESETS["paper"]
        self.backbone = Backbone(self.config)
        self.motion = MotionHead(self.backbone.out_channels, self.config)
        self.descriptor = DescriptorHead(self.backbone.out_channels, self.config)

    def forward_logits(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`(B, 1, H, W) -> (B, 3, H/8, W/8)` logits, `(B, 128, H/s, W/s)` unit descriptors."""
        features = self.backbone(image)
        return self.motion(features), self.descriptor(features)

    def forward(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`(B, 1, H, W) -> (B, 3, H/8, W/8)` class probabilities, `(B, 128, H/s, W/s)` unit descriptors."""
        logits, desc = self.forward_logits(image)
        return torch.softmax(logits, dim=1), desc


def cell_offset_px(stride: int) -> float:
    """Pixel coordinate of the centre of cell 0 of a map with `stride` (cell i spans pixels `stride i ..`)."""
    return (stride - 1) / 2


def config_to_dict(config: MDNetConfig) -> dict:
    """The config as plain floats, for a checkpoint."""
    return asdict(config)


def fused_for_inference(net: MDNet) -> MDNet:
    """An eval-mode copy of `net` with every BatchNorm folded into the convolution before it.

    Same outputs up to float rounding; faster on CPU, BatchNorm being a separate memory-bound sweep over every
    feature map (bench/bench_frontend.py times the pass). Not for training (no BN statistics).
    """
    fused = copy.deepcopy(net).eval()
    for block in fused.modules():
        if isinstance(block, nn.Sequential) and len(block) == 3 and isinstance(block[1], nn.BatchNorm2d):
            conv = block[0]
            assert isinstance(conv, nn.Conv2d), f"conv-bn-relu block starts with {type(conv).__name__}"
            block[0] = fuse_conv_bn_eval(conv, block[1])
            block[1] = nn.Identity()
    return fused
