"""HPatches-style descriptor matching: mean matching accuracy at 1/3/5 px on image pairs with known homographies,
for MD-Net, its HardNet teacher, ORB and SIFT, all described at the same FAST corners (the pipeline's
bucketed detector, `frontend.fast.detect_fast`).

A sequence folder holds `1.png .. k.png` and `H_1_j` (3x3, image 1 -> image j). Matches are mutual nearest
neighbours; a match is correct when `H_1_j` carries the first point within t px of the second.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch

from mdvio.errors import InputError
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.fast import detect_fast
from mdvio.frontend.mdnet import MDNet, cell_offset_px
from mdvio.frontend.mdnet_presets import STRIDE
from mdvio.frontend.sampling import sample_descriptors
from mdvio.training.data import to_tensor
from mdvio.training.hardnet import DENSE_OFFSET_PX, DENSE_STRIDE, HardNetDense

THRESHOLDS_PX = (1, 3, 5)
N_CORNERS = 500
FAST_THRESHOLD = FrontendConfig().detection.fast_threshold  # the pipeline's detector setting
BORDER_PX = 20  # ORB drops keypoints closer than ~16 px to the border; keep one corner set for all methods
METHODS = ("mdnet", "teacher", "orb", "sift")


def read_sequence(folder: str | Path) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Grayscale images `[1.png, 2.png, ...]` and homographies `[H_1_2, H_1_3, ...]` of an HPatches folder."""
    folder = Path(folder)
    images, homographies = [], []
    for k in range(1, 100):
        path = folder / f"{k}.png"
        if not path.is_file():
            break
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise InputError(f"{path}: cannot decode image")
        images.append(img)
        if k > 1:
            h_path = folder / f"H_1_{k}"
            if not h_path.is_file():
                raise InputError(f"{h_path}: homography file missing")
            homographies.append(np.loadtxt(h_path).reshape(3, 3))
    if len(images) < 2:
        raise InputError(f"{folder}: needs at least 1.png and 2.png")
    return images, homographies


def _network_input(gray: np.ndarray, scale: float) -> tuple[torch.Tensor, float]:
    """The image resized by `scale` to a multiple of 8 (as the classifier), and the scale actually applied."""
    w = max(32, int(round(gray.shape[1] * scale / STRIDE)) * STRIDE)
    h = max(32, int(round(gray.shape[0] * scale / STRIDE)) * STRIDE)
    small = cv2.resize(gray, (w, h), interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    return to_tensor(small), w / gray.shape[1]


@torch.no_grad()
def describe(method: str, gray: np.ndarray, uv: np.ndarray, net: MDNet | None, teacher: HardNetDense | None):
    """Descriptors of `method` at pixels `uv (N, 2)`: `(uv_kept (M, 2), desc (M, D))`, float or binary."""
    if method in ("mdnet", "teacher"):
        if net is None:
            raise ValueError(f"method {method!r} needs the MD-Net (the teacher sees images at its input scale)")
        x, s = _network_input(gray, net.config.input_scale)
        if method == "mdnet":
            stride = net.config.desc_stride
            desc = sample_descriptors(net.eval().forward_logits(x)[1], uv, stride, cell_offset_px(stride), s)
        else:
            if teacher is None:
                raise ValueError("method 'teacher' needs the teacher network")
            desc = sample_descriptors(teacher.eval()(x), uv, DENSE_STRIDE, DENSE_OFFSET_PX, s)
        return uv, desc.numpy()
    keypoints = [cv2.KeyPoint(float(u), float(v), 31.0, 0.0) for u, v in uv]
    extractor: cv2.Feature2D = cv2.ORB.create() if method == "orb" else cv2.SIFT.create()
    kept, cv_desc = extractor.compute(gray, keypoints)
    return np.array([k.pt for k in kept], np.float32).reshape(-1, 2), cv_desc


def _corners(gray: np.ndarray) -> np.ndarray:
    return detect_fast(gray, FAST_THRESHOLD, N_CORNERS, border_px=BORDER_PX).astype(np.float32).reshape(-1, 2)


def mutual_matches(desc_a: np.ndarray, desc_b: np.ndarray, binary: bool) -> np.ndarray:
    """Mutual nearest-neighbour index pairs `(M, 2)`."""
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING if binary else cv2.NORM_L2, crossCheck=True)
    matches = matcher.match(desc_a, desc_b) if len(desc_a) and len(desc_b) else []
    return np.array([(m.queryIdx, m.trainIdx) for m in matches], int).reshape(-1, 2)


def pair_accuracy(
    method: str, img_a: np.ndarray, img_b: np.ndarray, H_b_a: np.ndarray, net=None, teacher=None
) -> dict[str, float]:
    """Fraction of mutual matches within each threshold (px) for one pair, and the match count."""
    uv_a, da = describe(method, img_a, _corners(img_a), net, teacher)
    uv_b, db = describe(method, img_b, _corners(img_b), net, teacher)
    m = mutual_matches(np.ascontiguousarray(da), np.ascontiguousarray(db), method == "orb")
    out = {"matches": float(len(m))}
    if len(m) == 0:
        return out | {f"mma@{t}": 0.0 for t in THRESHOLDS_PX}
    warped = cv2.perspectiveTransform(uv_a[m[:, 0]].reshape(-1, 1, 2).astype(np.float64), H_b_a).reshape(-1, 2)
    err = np.linalg.norm(warped - uv_b[m[:, 1]], axis=1)
    return out | {f"mma@{t}": float(np.mean(err <= t)) * 100.0 for t in THRESHOLDS_PX}


def sequence_accuracy(folder: str | Path, net: MDNet, teacher: HardNetDense) -> dict[str, dict]:
    """MMA (percent) per method: each pair 1->k, and their mean, for every method of `METHODS`."""
    images, homographies = read_sequence(folder)
    result = {}
    for method in METHODS:
        pairs = {
            f"1-{k + 2}": pair_accuracy(method, images[0], images[k + 1], H, net, teacher)
            for k, H in enumerate(homographies)
        }
        mean = {key: float(np.mean([p[key] for p in pairs.values()])) for key in next(iter(pairs.values()))}
        result[method] = {"pairs": pairs, "mean": mean}
    return result
