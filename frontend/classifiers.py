"""Motion-attribute classifiers behind one interface: MD-Net, a label oracle that reads synthetic labels, and a
motion oracle that reads the synthetic truth of motion (`moving_now`: a parked car is static to it).

A classifier looks at one image once (`analyse`) and returns an `ImageAnalysis`, which is then sampled at any
corners: class probabilities `(N, 3)` in class-id order (unstable, moving, static), and for MD-Net the 128-d
descriptors of the same pass.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import torch

from mdvio.classes import MOVING, NUM_CLASSES, STATIC, UNSTABLE, VOID
from mdvio.errors import InputError
from mdvio.frontend.mdnet import MDNet, cell_offset_px, fused_for_inference
from mdvio.frontend.mdnet_presets import STRIDE
from mdvio.frontend.sampling import sample_descriptors, sample_map


class ImageAnalysis(Protocol):
    """One classifier pass over one image."""

    def class_probs_at(self, uv: np.ndarray) -> np.ndarray:
        """`(N, 2)` pixels -> `(N, 3)` P(unstable, moving, static)."""
        ...

    def descriptors_at(self, uv: np.ndarray) -> np.ndarray | None:
        """`(N, 2)` pixels -> `(N, D)` descriptors, or None when this classifier has none."""
        ...

    def class_map(self) -> np.ndarray:
        """`(h, w)` uint8 class id of each cell (255 void), at the analysis's own resolution (the viewer's layer)."""
        ...


class Classifier(Protocol):
    """Anything that turns an image into an `ImageAnalysis`."""

    name: str
    # True when `class_probs_at` gives calibrated probabilities, which the filter's drop thresholds are set for;
    # label shares (the oracle) go by argmax
    probabilistic: bool

    def analyse(self, image: np.ndarray, t_ns: int) -> ImageAnalysis:
        """Analyse the `(H, W)` uint8 image taken at `t_ns`."""
        ...


@dataclass
class MDNetAnalysis:
    """MD-Net's two maps for one image, `(1, 3, h, w)` probabilities and `(1, 128, u h, u w)` descriptors."""

    probs: torch.Tensor
    desc: torch.Tensor
    input_scale: float

    def class_probs_at(self, uv: np.ndarray) -> np.ndarray:
        """Bilinear probabilities at `(N, 2)` pixels, renormalised to sum to 1: `(N, 3)`."""
        p = sample_map(self.probs, uv, STRIDE, cell_offset_px(STRIDE), self.input_scale).numpy().astype(np.float64)
        return p / np.maximum(p.sum(axis=1, keepdims=True), 1e-12)

    def descriptors_at(self, uv: np.ndarray) -> np.ndarray:
        """Bilinear unit descriptors at `(N, 2)` pixels: `(N, 128)` float32."""
        stride = STRIDE * self.probs.shape[-1] // self.desc.shape[-1]  # the descriptor map may be finer
        return sample_descriptors(self.desc, uv, stride, cell_offset_px(stride), self.input_scale).numpy()

    def class_map(self) -> np.ndarray:
        """`(h, w)` uint8 argmax class of each network cell (stride `STRIDE` at the input scale)."""
        return self.probs[0].argmax(dim=0).to(torch.uint8).numpy()


class MDNetClassifier:
    """MD-Net inference: weights loaded once, BatchNorm folded, a fixed number of threads; the pass by torch
    (`torch.inference_mode`) or by ONNX Runtime (`runtime="onnxruntime"`, `frontend.mdnet_onnx`).

    The image is resized by the network's `input_scale` and scaled to [0, 1].
    """

    name = "mdnet"
    probabilistic = True

    def __init__(self, net: MDNet, num_threads: int | None = 2, runtime: str = "torch") -> None:
        # channels-last lets oneDNN's CPU convolutions skip layout reorders (bench/bench_frontend.py times the pass)
        self.net = fused_for_inference(net).to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        if num_threads:
            torch.set_num_threads(int(num_threads))
        self._onnx = None
        if runtime == "onnxruntime":
            from mdvio.frontend.mdnet_onnx import OnnxSession

            self._onnx = OnnxSession(net, num_threads)
        elif runtime != "torch":
            raise InputError(f"unknown MD-Net runtime {runtime!r}; choose torch or onnxruntime")

    def image_tensor(self, image: np.ndarray) -> torch.Tensor:
        """`(H, W)` uint8 -> `(1, 1, H*s, W*s)` float in [0, 1], s = the network's input scale."""
        scale = self.net.config.input_scale
        if scale != 1.0:
            h, w = image.shape
            size = (max(8, int(round(w * scale))), max(8, int(round(h * scale))))
            image = cv2.resize(image, size, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
        return torch.from_numpy(np.ascontiguousarray(image)).float().div_(255.0)[None, None]

    def analyse(self, image: np.ndarray, t_ns: int = 0) -> MDNetAnalysis:
        """One network pass over the `(H, W)` uint8 image."""
        if self._onnx is not None:
            probs, desc = self._onnx(self.image_tensor(image))
        else:
            with torch.inference_mode():
                probs, desc = self.net(self.image_tensor(image).contiguous(memory_format=torch.channels_last))
        return MDNetAnalysis(probs.contiguous(), desc.contiguous(), self._effective_scale(image))

    def _effective_scale(self, image: np.ndarray) -> float:
        """Horizontal resize factor actually applied (rounding the size changes it slightly)."""
        scale = self.net.config.input_scale
        return 1.0 if scale == 1.0 else max(8, int(round(image.shape[1] * scale))) / image.shape[1]


@dataclass
class LabelAnalysis:
    """A label image `(H, W)` uint8 of class ids (255 void) looked at around each corner."""

    labels: np.ndarray
    radius_px: int

    def class_probs_at(self, uv: np.ndarray) -> np.ndarray:
        """Share of each class among the non-void labels in the `(2r+1)^2` window at each corner: `(N, 3)`.

        A window that is all void gives uniform probabilities, which the motion filter treats as uncertain.
        """
        uv = np.asarray(uv, np.float64).reshape(-1, 2)
        if len(uv) == 0:  # a frame where every corner was lost (e.g. after a divergence)
            return np.zeros((0, NUM_CLASSES))
        h, w = self.labels.shape
        r = self.radius_px
        offsets = np.arange(-r, r + 1)
        cols = np.clip(np.rint(uv[:, 0])[:, None] + offsets[None, :], 0, w - 1).astype(int)
        rows = np.clip(np.rint(uv[:, 1])[:, None] + offsets[None, :], 0, h - 1).astype(int)
        window = self.labels[rows[:, :, None], cols[:, None, :]].reshape(len(uv), -1)
        counts = np.stack([(window == c).sum(axis=1) for c in range(NUM_CLASSES)], axis=1).astype(np.float64)
        total = counts.sum(axis=1, keepdims=True)
        return np.where(total > 0, counts / np.maximum(total, 1), 1.0 / NUM_CLASSES)

    def class_map(self) -> np.ndarray:
        """The label image itself: `(H, W)` uint8 class ids, 255 void."""
        return self.labels

    def descriptors_at(self, uv: np.ndarray) -> None:
        """The oracle has no descriptors."""
        return None


class LabelOracle:
    """Ground-truth classifier for synthetic sequences: reads `<labels_dir>/<t_ns>.png`.

    Label ids: 0 unstable, 1 moving, 2 static, 255 void. `radius_px` widens the look-up so a corner on the
    silhouette of a moving object counts as partly moving.
    """

    name = "oracle"
    probabilistic = False

    def __init__(self, labels_dir: str | Path, radius_px: int = 2) -> None:
        self.labels_dir = Path(labels_dir)
        self.radius_px = int(radius_px)
        if not self.labels_dir.is_dir():
            raise InputError(f"{self.labels_dir}: label folder not found (expected mav0/cam0/labels/<t_ns>.png)")

    def analyse(self, image: np.ndarray, t_ns: int) -> LabelAnalysis:
        """The label image of `t_ns`; InputError when it is missing, unreadable or of the wrong size."""
        path = self.labels_dir / f"{int(t_ns)}.png"
        labels = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if labels is None:
            raise InputError(f"{path}: label image missing or unreadable")
        if labels.ndim != 2 or labels.shape != image.shape:
            raise InputError(f"{path}: label image is {labels.shape}, expected {image.shape} single-channel")
        bad = ~np.isin(labels, (0, 1, 2, VOID))
        if bad.any():
            raise InputError(f"{path}: label ids must be 0, 1, 2 or 255, found {np.unique(labels[bad])[:5]}")
        return LabelAnalysis(labels, self.radius_px)


class MotionOracle:
    """Motion-truth classifier for synthetic sequences: a corner is moving where its surface moves at that instant
    (`<cam_dir>/moving_now/<t_ns>.png`, 1 moving, 0 not, 255 void, as `vio synth` writes it), else unstable where
    the class label (`<cam_dir>/labels/<t_ns>.png`) says unstable, else static. So parked cars and people
    standing still are static, a billboard truck labelled building is moving. The window and void handling are
    `LabelOracle`'s (`radius_px` around each corner; void where either image is void).
    """

    name = "motion-oracle"
    probabilistic = False

    def __init__(self, labels_dir: str | Path, radius_px: int = 2) -> None:
        self.classes = LabelOracle(labels_dir, radius_px)
        moving_dir = self.classes.labels_dir.parent / "moving_now"
        if not moving_dir.is_dir():
            raise InputError(
                f"{moving_dir}: motion-truth folder not found (expected mav0/cam0/moving_now/<t_ns>.png beside "
                "labels/; vio synth writes it)"
            )
        self.moving_now = LabelOracle(moving_dir, radius_px)
        self.radius_px = self.classes.radius_px

    def analyse(self, image: np.ndarray, t_ns: int) -> LabelAnalysis:
        """The class ids of `t_ns` from both images; InputError when either is missing, unreadable, of the wrong
        size, or holds ids outside its set."""
        labels = self.classes.analyse(image, t_ns).labels
        moving = self.moving_now.analyse(image, t_ns).labels
        if np.isin(moving, (0, 1, VOID), invert=True).any():
            raise InputError(f"{self.moving_now.labels_dir / f'{int(t_ns)}.png'}: moving_now ids must be 0, 1 or 255")
        classes = np.where(moving == 1, MOVING, np.where(labels == UNSTABLE, UNSTABLE, STATIC)).astype(np.uint8)
        classes[(labels == VOID) | (moving == VOID)] = VOID
        return LabelAnalysis(classes, self.radius_px)
