"""Descriptors at given corners, selectable for the ablation: MD-Net's head, ORB, or FREAK (OpenCV contrib).

All share the detector and tracker; the frontend uses them to verify tracks on frames where it classifies.
"""

from __future__ import annotations

from typing import Protocol

import cv2
import numpy as np

from mdvio.frontend.classifiers import ImageAnalysis
from mdvio.frontend.config import DESCRIPTORS

KEYPOINT_SIZE_PX = 31.0  # ORB's default patch size; FREAK ignores it at scale 1


class DescriptorExtractor(Protocol):
    """Computes descriptors at corners and compares them."""

    name: str
    max_distance: float  # a track whose descriptor moved further than this between checks is dropped

    def compute(
        self, image: np.ndarray, uv: np.ndarray, analysis: ImageAnalysis | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """`(N, 2)` pixels -> `(N, D)` descriptors and `(N,)` bool valid (False where none could be computed)."""
        ...

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Row-wise distance `(N, D), (N, D) -> (N,)`."""
        ...


class MDNetDescriptor:
    """MD-Net's 128-d unit descriptors, taken from the analysis of the same network pass; L2 distance."""

    name = "mdnet"

    def __init__(self, max_distance: float = 1.0) -> None:
        # unit vectors: 1.0 is a 60 degree angle; unrelated random descriptors sit near sqrt(2)
        self.max_distance = max_distance

    def compute(
        self, image: np.ndarray, uv: np.ndarray, analysis: ImageAnalysis | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Descriptors of the MD-Net analysis at `uv`; needs an MD-Net analysis of this image."""
        desc = None if analysis is None else analysis.descriptors_at(uv)
        if desc is None:
            raise ValueError("mdnet descriptors need an MD-Net analysis of the image")
        return desc, np.ones(len(desc), bool)

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Euclidean distance of unit descriptors."""
        return np.linalg.norm(a - b, axis=1)


class OpenCvBinaryDescriptor:
    """ORB or FREAK (binary, Hamming distance) computed by OpenCV at the given corners."""

    def __init__(self, name: str, max_distance: float) -> None:
        self.name = name
        self.max_distance = max_distance
        self.extractor: cv2.Feature2D
        if name == "orb":
            self.extractor = cv2.ORB.create(edgeThreshold=15, patchSize=31)
        elif name == "freak":
            self.extractor = cv2.xfeatures2d.FREAK.create(orientationNormalized=True, scaleNormalized=False)
        else:
            raise ValueError(f"unknown binary descriptor {name!r}")

    def compute(
        self, image: np.ndarray, uv: np.ndarray, analysis: ImageAnalysis | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """`(N, 2) -> (N, 32 or 64)` uint8 descriptors; rows OpenCV dropped (too near the border) are invalid."""
        uv = np.asarray(uv, np.float32).reshape(-1, 2)
        keypoints = [cv2.KeyPoint(float(u), float(v), KEYPOINT_SIZE_PX, -1, 0, 0, i) for i, (u, v) in enumerate(uv)]
        kept, desc = self.extractor.compute(image, keypoints)
        out = np.zeros((len(uv), self.extractor.descriptorSize()), np.uint8)
        valid = np.zeros(len(uv), bool)
        if desc is not None and len(kept):
            ids = np.array([kp.class_id for kp in kept], int)
            out[ids], valid[ids] = desc, True
        return out, valid

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Hamming distance in bits."""
        return np.unpackbits(np.bitwise_xor(a, b), axis=1).sum(axis=1).astype(np.float64)


def make_descriptor(name: str) -> DescriptorExtractor | None:
    """The extractor for `--descriptor mdnet|orb|freak|none` (None for `none`)."""
    if name == "mdnet":
        return MDNetDescriptor()
    if name == "orb":
        return OpenCvBinaryDescriptor("orb", max_distance=64.0)  # of 256 bits
    if name == "freak":
        return OpenCvBinaryDescriptor("freak", max_distance=128.0)  # of 512 bits
    if name == "none":
        return None
    raise ValueError(f"unknown descriptor {name!r}; choose one of {DESCRIPTORS}")
