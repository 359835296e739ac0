"""The paper's Table III measure: the two-view RANSAC inlier ratio of descriptor matches between consecutive
frames, every method on the same FAST corners (the pipeline's detector).

Matches are mutual nearest neighbours of the descriptors; the inlier ratio is the share of them that a
fundamental matrix from RANSAC (1 px, uncalibrated: real street folders carry no intrinsics) explains. With the
motion filter on, only corners MD-Net calls static in their frame are matched.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mdvio.frontend.classifiers import MDNetAnalysis, MDNetClassifier
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.descriptors import DescriptorExtractor, make_descriptor
from mdvio.frontend.fast import config_corners
from mdvio.frontend.motion_filter import static_mask

METHODS = ("mdnet-on", "mdnet-off", "orb", "freak")
MIN_MATCHES = 8  # the fundamental matrix's 8-point minimum
_PIPELINE = FrontendConfig()  # the table scores the pipeline's own RANSAC bound and confidence


@dataclass
class FrameFeatures:
    """One frame's corners `(N, 2)` and their descriptors `(N, D)` for one method."""

    uv: np.ndarray
    desc: np.ndarray


def frame_features(
    method: str,
    gray: np.ndarray,
    analysis: MDNetAnalysis | None,
    config: FrontendConfig,
    n_corners: int,
    extractor: DescriptorExtractor | None = None,
) -> FrameFeatures:
    """FAST corners of `gray` described by `method` (`METHODS`): the MD-Net ones from `analysis` of this frame
    (`mdnet-on` keeps the static corners only), ORB / FREAK by `extractor` (made here when None)."""
    uv = config_corners(gray, config, n_corners)
    if method.startswith("mdnet"):
        if analysis is None:
            raise ValueError(f"method {method!r} needs the MD-Net analysis of the frame")
        if method == "mdnet-on":
            uv = uv[static_mask(analysis.class_probs_at(uv), config.filter.drop_rule)]
        return FrameFeatures(uv, analysis.descriptors_at(uv))
    extractor = extractor or make_descriptor(method)
    if extractor is None:
        raise ValueError(f"method {method!r} has no descriptor")
    desc, valid = extractor.compute(gray, uv, None)
    return FrameFeatures(uv[valid], desc[valid])


def inlier_ratio(a: FrameFeatures, b: FrameFeatures, binary: bool) -> tuple[float | None, int]:
    """RANSAC inlier share of the mutual matches of `a` and `b`, and the match count (None below 8 matches)."""
    if len(a.uv) < MIN_MATCHES or len(b.uv) < MIN_MATCHES:
        return None, 0
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING if binary else cv2.NORM_L2, crossCheck=True)
    matches = matcher.match(np.ascontiguousarray(a.desc), np.ascontiguousarray(b.desc))
    if len(matches) < MIN_MATCHES:
        return None, len(matches)
    pa = np.array([a.uv[m.queryIdx] for m in matches], np.float64)
    pb = np.array([b.uv[m.trainIdx] for m in matches], np.float64)
    _, mask = cv2.findFundamentalMat(
        pa, pb, cv2.FM_RANSAC, _PIPELINE.ransac.ransac_threshold_px, _PIPELINE.ransac.ransac_confidence
    )
    return (float(mask.mean()) if mask is not None else 0.0), len(matches)


def sequence_inlier_ratios(
    frames: list[np.ndarray], net: MDNetClassifier, config: FrontendConfig | None = None, n_corners: int = 500
) -> dict[str, dict[str, float]]:
    """Per method: the mean inlier ratio over consecutive pairs of `frames`, the mean match count, and the
    pairs scored (a pair with under 8 matches is not)."""
    config = config or FrontendConfig()
    cv2.setRNGSeed(0)  # findFundamentalMat's RANSAC draws from OpenCV's generator
    analyses = [net.analyse(gray) for gray in frames]  # one pass a frame serves the filter-on and -off rows
    out = {}
    for method in METHODS:
        binary = not method.startswith("mdnet")
        extractor = None if not binary else make_descriptor(method)
        feats = [
            frame_features(method, gray, analysis if not binary else None, config, n_corners, extractor)
            for gray, analysis in zip(frames, analyses, strict=True)
        ]
        scored = [inlier_ratio(a, b, binary) for a, b in zip(feats[:-1], feats[1:], strict=True)]
        ratios = [r for r, _ in scored if r is not None]
        out[method] = {
            "inlier_ratio": float(np.mean(ratios)) if ratios else float("nan"),
            "matches": float(np.mean([n for _, n in scored])) if scored else 0.0,
            "pairs": len(ratios),
        }
    return out
