"""The paper's Table III on a real image folder: two-view RANSAC inlier ratio over consecutive frame pairs for
MD-Net with the motion filter on and off, ORB and FREAK, all on the same FAST corners.

Usage: python bench/inlier_ratio.py [--images ../shared/data/camvid/val] [--weights FILE] [--out FILE.json]
(CamVid's val folder is one 15 Hz stretch of street video: consecutive files are consecutive frames.)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mdvio.datasets.labelled.images import read_gray
from mdvio.frontend.classifiers import MDNetClassifier
from mdvio.frontend.two_view_inliers import sequence_inlier_ratios
from mdvio.frontend.weights import load_mdnet
from mdvio.shared_data import shared_data
from mdvio.vio.tools.classify_images import list_images

DEFAULT_IMAGES = Path(shared_data("camvid", "val"))


def main(argv: list[str]) -> int:
    """Score every method on the folder and print one row each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", default=str(DEFAULT_IMAGES), help="folder of consecutive frames")
    parser.add_argument("--weights", default=None, help="MD-Net weights (default: the packaged ones)")
    parser.add_argument("--out", default=None, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    frames = [read_gray(path) for _, path in list_images(args.images)]
    result = sequence_inlier_ratios(frames, MDNetClassifier(load_mdnet(args.weights)))
    print(f"{len(frames)} frames of {args.images}, weights {args.weights or 'packaged default'}")
    print(f"{'method':12s} {'inlier ratio':>12s} {'matches':>8s} {'pairs':>6s}")
    for method, row in result.items():
        print(f"{method:12s} {100 * row['inlier_ratio']:11.1f}% {row['matches']:8.1f} {row['pairs']:6d}")
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
