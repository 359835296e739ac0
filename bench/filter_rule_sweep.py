"""Pick the motion filter's per-class drop thresholds on real labelled frames, and score them where they were not
picked: on the other half of CamVid val and on the real EuRoC room (nothing moves there: every drop is wrong).

The thresholds maximise (static corners kept + moving corners dropped) on the first half of CamVid val's frames,
subject to dropping at least `--min-unstable-dropped` of the unstable corners; the argmax rule is scored beside.

Usage: python bench/filter_rule_sweep.py [--weights FILE] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from mdvio.classes import MOVING, STATIC, UNSTABLE
from mdvio.datasets.labelled.camvid import read_pair_list
from mdvio.datasets.labelled.images import read_gray
from mdvio.datasets.labelled.motion_labels import class_map_lut
from mdvio.frontend.classifiers import MDNetClassifier
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.fast import config_corners
from mdvio.frontend.motion_filter import DropRule, static_mask
from mdvio.frontend.weights import load_mdnet
from mdvio.shared_data import shared_data

GRID = np.round(np.arange(0.05, 1.0, 0.05), 2)


def corner_probs(classifier: MDNetClassifier, gray: np.ndarray, config: FrontendConfig) -> tuple:
    """FAST corners of `gray` as the frontend detects them, and MD-Net's class probabilities at them."""
    uv = config_corners(gray, config)
    return uv, classifier.analyse(gray).class_probs_at(uv)


def scores(keep: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """Percent of true-static corners kept, of true-moving and true-unstable corners dropped."""
    return {
        "static_kept": 100 * float(keep[labels == STATIC].mean()),
        "moving_dropped": 100 * float((~keep[labels == MOVING]).mean()),
        "unstable_dropped": 100 * float((~keep[labels == UNSTABLE]).mean()),
    }


def pick_rule(probs: np.ndarray, labels: np.ndarray, min_unstable_dropped: float) -> DropRule:
    """The grid rule with the most static kept + moving dropped among those dropping enough unstable corners."""
    best, best_score = None, -1.0
    for unstable_at in GRID:
        for moving_at in GRID:
            rule = DropRule(float(unstable_at), float(moving_at))
            s = scores(static_mask(probs, rule), labels)
            if s["unstable_dropped"] >= min_unstable_dropped and s["static_kept"] + s["moving_dropped"] > best_score:
                best, best_score = rule, s["static_kept"] + s["moving_dropped"]
    if best is None:
        raise SystemExit(f"no threshold pair drops {min_unstable_dropped} % of the unstable corners")
    return best


def main(argv: list[str]) -> int:
    """Collect the corners, pick the rule on the first half, print and write every score."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", default=None, help="MD-Net weights (default: the packaged ones)")
    parser.add_argument("--min-unstable-dropped", type=float, default=95.0, help="percent, on the picking half")
    parser.add_argument("--out", default=None, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    config, classifier = FrontendConfig(), MDNetClassifier(load_mdnet(args.weights))
    lut = class_map_lut("camvid")
    pairs = read_pair_list(Path(shared_data("camvid")), "val")
    probs, labels, half = [], [], []
    for i, (image, label) in enumerate(pairs):
        uv, p = corner_probs(classifier, read_gray(image), config)
        ids = lut[cv2.imread(str(label), cv2.IMREAD_UNCHANGED)]
        u, v = np.rint(uv).astype(int).T
        probs.append(p), labels.append(ids[v, u]), half.append(np.full(len(uv), i >= len(pairs) // 2))
    probs, labels, half = np.concatenate(probs), np.concatenate(labels), np.concatenate(half)
    euroc_dir = Path(shared_data("euroc_v101_micro")) / "mav0" / "cam0" / "data"
    euroc = np.concatenate([corner_probs(classifier, read_gray(p), config)[1] for p in sorted(euroc_dir.glob("*.png"))])
    rule = pick_rule(probs[~half], labels[~half], args.min_unstable_dropped)
    result = {"rule": {"unstable_at": rule.unstable_at, "moving_at": rule.moving_at}}
    for name, r in (("argmax", None), ("picked", rule)):
        result[name] = {
            **{k: round(v, 1) for k, v in scores(static_mask(probs[half], r), labels[half]).items()},
            "euroc_static_kept": round(100 * float(static_mask(euroc, r).mean()), 1),
        }
    print(json.dumps(result, indent=2))
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
