"""32x32 patch pairs with exact correspondences from real frames, SuperPoint-style: the second view is the
frame warped by a random homography (rotation, scale, perspective, shift) and re-lit, blurred and noised, so
the teacher sees real texture under the viewpoint changes a plane undergoes (HPatches' kind of change).

Frames come from any folder `image_paths` understands: EuRoC (`mav0/cam0/data`), a CamVid-style list file
(`train.txt`), Cityscapes (`leftImg8bit/train`), or a plain folder of images.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mdvio.datasets.labelled.camvid import read_pair_list
from mdvio.datasets.labelled.cityscapes import list_cityscapes
from mdvio.datasets.labelled.images import IMAGE_SUFFIXES, read_gray
from mdvio.errors import InputError
from mdvio.training.augment import photometric
from mdvio.training.hardnet import PATCH_SIZE
from mdvio.training.patches import cut_patches, strongest_corners


def image_paths(folder: str | Path, split: str = "train") -> list[Path]:
    """The frames of `folder` (see the module docstring), sorted.

    Raises:
        InputError: when the folder holds no frame in any of the layouts.
    """
    root = Path(folder)
    if (root / "mav0" / "cam0" / "data").is_dir():
        paths = sorted((root / "mav0" / "cam0" / "data").glob("*.png"))
    elif (root / f"{split}.txt").is_file():
        paths = [image for image, _ in read_pair_list(root, split)]
    elif (root / "leftImg8bit").is_dir():
        paths = [item.image_path for item in list_cityscapes(root, split)]
    else:
        paths = sorted(p for p in root.glob("*") if p.suffix.lower() in IMAGE_SUFFIXES) if root.is_dir() else []
    if not paths:
        raise InputError(f"{root}: no frames found (EuRoC, {split}.txt, leftImg8bit/ or image files)")
    return paths


def random_homography(
    rng: np.random.Generator, shape: tuple[int, int], max_rot_deg: float, max_log2_scale: float, max_persp: float
) -> np.ndarray:
    """A random `(3, 3)` homography about the image centre: rotation, isotropic scale, perspective (corner
    displacements up to `max_persp` of the image size) and a small shift."""
    h, w = shape
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float32)
    moved = corners + rng.uniform(-max_persp, max_persp, (4, 2)).astype(np.float32) * np.array([w, h], np.float32)
    H = cv2.getPerspectiveTransform(corners, moved)
    A = np.eye(3)
    A[:2] = cv2.getRotationMatrix2D(
        (w / 2, h / 2), rng.uniform(-max_rot_deg, max_rot_deg), 2.0 ** rng.uniform(-max_log2_scale, max_log2_scale)
    )
    A[:2, 2] += rng.uniform(-0.05, 0.05, 2) * np.array([w, h])
    return A @ H


def homography_pairs(
    gray: np.ndarray, n_pairs: int, rng: np.random.Generator, warp: tuple[float, float, float]
) -> np.ndarray:
    """Up to `n_pairs` patch pairs `(N, 2, 32, 32)` uint8 of one frame and its random homographic view.

    `warp = (max_rot_deg, max_log2_scale, max_persp)` (`random_homography`). Corners whose patch would leave
    either image are dropped.
    """
    H = random_homography(rng, gray.shape, *warp)
    warped = cv2.warpPerspective(gray, H, (gray.shape[1], gray.shape[0]), flags=cv2.INTER_LINEAR)
    uv_a = strongest_corners(gray, 3 * n_pairs, border_px=PATCH_SIZE // 2 + 1)
    if len(uv_a) == 0:
        return np.zeros((0, 2, PATCH_SIZE, PATCH_SIZE), np.uint8)
    uv_b = cv2.perspectiveTransform(uv_a.reshape(-1, 1, 2).astype(np.float64), H).reshape(-1, 2)
    b = PATCH_SIZE // 2 + 1
    inside = (uv_b[:, 0] >= b) & (uv_b[:, 0] < gray.shape[1] - b) & (uv_b[:, 1] >= b) & (uv_b[:, 1] < gray.shape[0] - b)
    pick = np.flatnonzero(inside)[:n_pairs]
    if len(pick) == 0:
        return np.zeros((0, 2, PATCH_SIZE, PATCH_SIZE), np.uint8)
    pa = cut_patches(gray, uv_a[pick])
    pb = cut_patches(photometric(rng, warped), uv_b[pick])
    return np.clip(np.stack([pa, pb], axis=1), 0, 255).round().astype(np.uint8)


def mine_real_pairs(
    folders: tuple[str, ...],
    views_per_folder: int,
    pairs_per_view: int,
    seed: int,
    scale: float,
    warp: tuple[float, float, float],
) -> np.ndarray:
    """Patch pairs `(N, 2, 32, 32)` uint8 from `views_per_folder` frames of each folder (evenly spaced), each
    resized by `scale` (the teacher's mining resolution) and warped once; seeded."""
    rng = np.random.default_rng([seed, 13])
    out = [np.zeros((0, 2, PATCH_SIZE, PATCH_SIZE), np.uint8)]
    for folder in folders:
        paths = image_paths(folder)
        for index in np.linspace(0, len(paths) - 1, min(views_per_folder, len(paths))).round().astype(int):
            gray = read_gray(paths[index])
            size = (round(gray.shape[1] * scale), round(gray.shape[0] * scale))
            gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA) if scale != 1.0 else gray
            out.append(homography_pairs(gray, pairs_per_view, rng, warp))
    return np.concatenate(out)
