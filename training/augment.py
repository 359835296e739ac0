"""Augmentation of grayscale training frames: cell-aligned crops (labels and teacher targets follow) and
photometric changes (brightness, contrast, gamma, blur, vignetting, lower resolution, noise) applied to the
student's input only: real cameras differ from each other and from the renders in all of these.

The teacher's targets come from the clean frame, so the student learns descriptors that survive the changes.
Scale augmentation is done when frames are prepared (`data.prepare_frames`), since the teacher must see the
rescaled frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mdvio.frontend.mdnet_presets import STRIDE


@dataclass(frozen=True)
class PhotometricConfig:
    """Ranges of the random photometric changes (uniform draws)."""

    gain: tuple[float, float] = (0.6, 1.4)  # contrast multiplier around the mean
    bias: tuple[float, float] = (-30.0, 30.0)  # brightness offset, grey levels
    gamma: tuple[float, float] = (0.7, 1.4)
    blur_prob: float = 0.3
    blur_sigma_px: tuple[float, float] = (0.5, 1.5)
    noise_std: tuple[float, float] = (0.0, 6.0)  # grey levels
    vignette_prob: float = 0.3  # lens fall-off: brightness x (1 - k r^2), r = 1 at the crop's corner
    vignette_k: tuple[float, float] = (0.1, 0.5)
    lowres_prob: float = 0.2  # a cheaper camera: down-sampled by a factor, then back up (bilinear)
    lowres_factor: tuple[float, float] = (0.4, 0.8)


def random_cell_crop(rng: np.random.Generator, frame_hw: tuple[int, int], crop_hw: tuple[int, int]) -> tuple[int, int]:
    """Top-left `(row, col)` of a crop, both multiples of the network stride so the crop's cells are the frame's."""
    rows = (frame_hw[0] - crop_hw[0]) // STRIDE
    cols = (frame_hw[1] - crop_hw[1]) // STRIDE
    if rows < 0 or cols < 0:
        raise ValueError(f"crop {crop_hw} larger than frame {frame_hw}")
    return STRIDE * int(rng.integers(0, rows + 1)), STRIDE * int(rng.integers(0, cols + 1))


def photometric(rng: np.random.Generator, gray: np.ndarray, cfg: PhotometricConfig = PhotometricConfig()) -> np.ndarray:
    """A randomly re-lit, possibly blurred and noisy copy of `gray (H, W)` uint8, as float32 in [0, 255]."""
    img: np.ndarray = gray.astype(np.float32)
    gamma = rng.uniform(*cfg.gamma)
    img = 255.0 * (img / 255.0) ** gamma
    mean = img.mean()
    img = (img - mean) * rng.uniform(*cfg.gain) + mean + rng.uniform(*cfg.bias)
    if rng.random() < cfg.blur_prob:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(*cfg.blur_sigma_px))
    if rng.random() < cfg.lowres_prob:
        f = rng.uniform(*cfg.lowres_factor)
        h, w = img.shape
        small = cv2.resize(img, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
        img = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)
    if rng.random() < cfg.vignette_prob:
        h, w = img.shape
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((u - (w - 1) / 2) ** 2 + (v - (h - 1) / 2) ** 2) / (((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2)
        img = img * (1.0 - rng.uniform(*cfg.vignette_k) * r2)
    img = img + rng.standard_normal(img.shape).astype(np.float32) * rng.uniform(*cfg.noise_std)
    return np.clip(img, 0.0, 255.0)
