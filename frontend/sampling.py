"""Bilinear sampling of dense network maps at pixel positions (the paper up-samples both MD-Net maps this way).

A map with `stride` s and `offset` o has its cell `(i, j)` centred on pixel `(u, v) = (s*j + o, s*i + o)` of the
image it was computed on; MD-Net cells (8x8 pooling blocks) have o = 3.5, the dense HardNet o = 4.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812 (the PyTorch idiom)


def pixels_to_cells(uv: torch.Tensor, stride: float, offset: float, input_scale: float = 1.0) -> torch.Tensor:
    """Pixel coordinates of the original image -> fractional cell indices of a map.

    `input_scale` is the factor the image was resized by before the network; resizing is centre-aligned
    (`u' = (u + 0.5) * scale - 0.5`, as `cv2.resize` and `F.interpolate(align_corners=False)` do).

    Shape: `(N, 2) -> (N, 2)` (column, row).
    """
    scaled = (uv + 0.5) * input_scale - 0.5
    return (scaled - offset) / stride


def sample_map(
    feature_map: torch.Tensor, uv: np.ndarray | torch.Tensor, stride: float, offset: float, input_scale: float = 1.0
) -> torch.Tensor:
    """Bilinearly sample `feature_map` at pixels `uv`; positions outside the map clamp to its border.

    Shape: `(1, C, h, w)`, `(N, 2)` -> `(N, C)`.
    """
    uv_t = torch.as_tensor(np.asarray(uv, dtype=np.float32)).reshape(-1, 2)
    if uv_t.shape[0] == 0:
        return feature_map.new_zeros((0, feature_map.shape[1]))
    h, w = feature_map.shape[-2:]
    cells = pixels_to_cells(uv_t, stride, offset, input_scale)
    # align_corners=True: -1 and +1 are the centres of the first and last cells
    grid = torch.stack([2.0 * cells[:, 0] / max(w - 1, 1) - 1.0, 2.0 * cells[:, 1] / max(h - 1, 1) - 1.0], dim=-1).to(
        feature_map.dtype
    )
    out = F.grid_sample(
        feature_map[:1], grid.view(1, 1, -1, 2), mode="bilinear", padding_mode="border", align_corners=True
    )
    return out[0, :, 0, :].T


def sample_descriptors(
    desc_map: torch.Tensor, uv: np.ndarray | torch.Tensor, stride: float, offset: float, input_scale: float = 1.0
) -> torch.Tensor:
    """`sample_map` followed by L2 re-normalisation (interpolating unit vectors shortens them).

    Shape: `(1, D, h, w)`, `(N, 2)` -> `(N, D)` unit rows.
    """
    return F.normalize(sample_map(desc_map, uv, stride, offset, input_scale), p=2, dim=1)
