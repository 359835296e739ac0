"""32x32 patch pairs with true correspondences, mined from synthetic view pairs (viewpoint, scale, blur and
lighting changes), for training and testing the HardNet teacher.

Corners (FAST) of the first view are carried into the second through the rendered depth and the two poses;
occluded or out-of-view points are dropped. Patches are cut at network resolution (the teacher describes
the same pixels MD-Net sees) and the second view is re-lit, blurred and noised. Optionally the second patch is
also cut rotated and scaled about its centre: the rendered view pairs rotate little in the image plane, real
viewpoint changes (HPatches) do.
"""

from __future__ import annotations

import cv2
import numpy as np

from mdvio.training.augment import photometric
from mdvio.training.hardnet import PATCH_SIZE
from mdvio.training.synthetic_source import (
    SequenceSpec,
    correspondences,
    frame_times,
    make_scene,
    render_view_pair,
)

FAST_THRESHOLD = 12


def strongest_corners(gray: np.ndarray, n: int, border_px: int) -> np.ndarray:
    """The `n` strongest FAST corners `(n, 2)` (u, v) at least `border_px` from the border."""
    keypoints = cv2.FastFeatureDetector.create(FAST_THRESHOLD, nonmaxSuppression=True).detect(gray)
    h, w = gray.shape
    keypoints = [k for k in keypoints if border_px <= k.pt[0] < w - border_px and border_px <= k.pt[1] < h - border_px]
    keypoints.sort(key=lambda k: -k.response)
    return np.array([k.pt for k in keypoints[:n]], np.float32).reshape(-1, 2)


def cut_patches(
    image: np.ndarray, uv: np.ndarray, angle_deg: np.ndarray | None = None, scale: np.ndarray | None = None
) -> np.ndarray:
    """32x32 patches `(N, 32, 32)` float32 centred on pixels `uv (N, 2)` (rows c-16..c+15, as the dense teacher).

    With `angle_deg` and `scale` `(N,)`, patch k is cut rotated by `angle_deg[k]` (counter-clockwise) and
    magnified by `scale[k]` about its centre pixel, which stays at patch row/column 16.
    """
    img = np.ascontiguousarray(image, dtype=np.float32)
    if len(uv) == 0:
        return np.zeros((0, PATCH_SIZE, PATCH_SIZE), np.float32)
    size = (PATCH_SIZE, PATCH_SIZE)
    if angle_deg is None:
        # getRectSubPix centres on (x, y) = patch pixel 15.5; shifting by -0.5 puts pixel c at patch row 16
        return np.stack([cv2.getRectSubPix(img, size, (float(u) - 0.5, float(v) - 0.5)) for u, v in uv])
    if scale is None:
        raise ValueError("cut_patches: angle_deg needs scale")
    out = []
    for (u, v), angle, s in zip(np.asarray(uv, float), angle_deg, scale, strict=True):
        M = cv2.getRotationMatrix2D((u, v), float(angle), float(s))
        M[:, 2] += PATCH_SIZE // 2 - np.array([u, v])
        out.append(cv2.warpAffine(img, M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT))
    return np.stack(out)


def _scaled(uv: np.ndarray, scale: float) -> np.ndarray:
    return (uv + 0.5) * scale - 0.5  # centre-aligned resize, as cv2.resize


def mine_sequence(
    spec: SequenceSpec,
    n_views: int,
    pairs_per_view: int,
    rng: np.random.Generator,
    scale: float,
    max_rot_deg: float,
    max_trans_m: float,
    warp: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Patch pairs `(N, 2, 32, 32)` uint8 from `n_views` view pairs of one sequence, at network `scale`.

    `warp = (max_rot_deg, max_log2_scale)`: uniform draws of the second patch's in-plane rotation and log2 scale
    (`cut_patches`).
    """
    scene = make_scene(spec)
    border = int(np.ceil(PATCH_SIZE / scale))
    out = []
    for t_s in frame_times(spec, n_views):
        frame_a, frame_b = render_view_pair(scene, float(t_s), rng, max_rot_deg, max_trans_m)
        uv_a = strongest_corners(frame_a.gray, 3 * pairs_per_view, border)
        uv_a, uv_b = correspondences(scene, frame_a, frame_b, uv_a.astype(float), border)
        uv_a, uv_b = uv_a[:pairs_per_view], uv_b[:pairs_per_view]
        if len(uv_a) == 0:
            continue
        size = (round(frame_a.gray.shape[1] * scale), round(frame_a.gray.shape[0] * scale))
        img_a = cv2.resize(frame_a.gray, size, interpolation=cv2.INTER_AREA)
        img_b = photometric(rng, cv2.resize(frame_b.gray, size, interpolation=cv2.INTER_AREA))
        pa = cut_patches(img_a, _scaled(uv_a, scale))
        at_b = _scaled(uv_b, scale)
        if any(warp):
            angle = rng.uniform(-warp[0], warp[0], len(at_b))
            pb = cut_patches(img_b, at_b, angle, 2.0 ** rng.uniform(-warp[1], warp[1], len(at_b)))
        else:
            pb = cut_patches(img_b, at_b)
        out.append(np.stack([pa, pb], axis=1))
    if not out:
        return np.zeros((0, 2, PATCH_SIZE, PATCH_SIZE), np.uint8)
    return np.clip(np.concatenate(out), 0, 255).round().astype(np.uint8)


def mine_pairs(
    specs: tuple[SequenceSpec, ...],
    n_views: int,
    pairs_per_view: int,
    seed: int,
    scale: float,
    max_rot_deg: float,
    max_trans_m: float,
    warp: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Patch pairs `(N, 2, 32, 32)` uint8 from every sequence of `specs`, seeded (`warp` as `mine_sequence`)."""
    rng = np.random.default_rng([seed, 7])
    parts = [mine_sequence(s, n_views, pairs_per_view, rng, scale, max_rot_deg, max_trans_m, warp) for s in specs]
    return np.concatenate(parts)
