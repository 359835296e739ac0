"""Measure the synthetic generator: render frames/s (with and without distortion), end-to-end `vio synth`
frames/s and bytes per sequence-second; optionally save the docs figure of a dynamic frame beside its labels.

    python bench/bench_synth.py [--frames 60] [--figure docs/synthetic_dynamic.png]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.classes import MOVING
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.scene import SyntheticScene
from mdvio.datasets.synthetic.sequence import SynthConfig, euroc_camera, generate_sequence
from mdvio.datasets.synthetic.world import make_world

# BGR colours of the motion ids in the figure: unstable green, moving red, static blue, void black.
MOTION_COLOURS = {0: (60, 200, 60), 1: (40, 40, 230), 2: (200, 120, 40), 255: (0, 0, 0)}


def render_fps(motion: str, distortion: str, n_frames: int) -> float:
    """Frames/s of `SyntheticScene.render` on the dynamic preset at 752x480, 20 Hz stamps."""
    scene = SyntheticScene(
        make_world("dynamic", 0), euroc_camera(distortion), EUROC_T_B_C0, make_trajectory(motion, n_frames / 20 + 1, 0)
    )
    scene.render(0.0)
    start = time.perf_counter()
    for k in range(1, n_frames + 1):
        scene.render(k / 20.0)
    return n_frames / (time.perf_counter() - start)


def sequence_rate(duration_s: float) -> tuple[float, float]:
    """End-to-end `generate_sequence` frames/s and bytes per sequence-second (dynamic, radtan, handheld)."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        out = generate_sequence(SynthConfig(preset="dynamic", seed=0, duration_s=duration_s), Path(tmp), progress=False)
        elapsed = time.perf_counter() - start
        n_bytes = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
        mav0_bytes = sum(p.stat().st_size for p in (out / "mav0").rglob("*") if p.is_file())
    n_frames = int(duration_s * 20) + 1
    print(f"  mav0 only (no cityscapes copy): {mav0_bytes / duration_s / 1e6:.2f} MB per sequence-second")
    return n_frames / elapsed, n_bytes / duration_s


def save_figure(path: Path, seed: int = 0) -> None:
    """The dynamic frame with the largest moving share in [0.3, 0.6], beside its colour-coded motion labels."""
    scene = SyntheticScene(
        make_world("dynamic", seed), euroc_camera("radtan"), EUROC_T_B_C0, make_trajectory("handheld", 20.0, seed)
    )
    best = None
    for t in np.arange(0.0, 20.0, 0.25):
        frame = scene.render(float(t))
        share = float(np.mean(frame.motion_labels == MOVING))
        if 0.3 <= share <= 0.6 and (best is None or share > best[0]):
            best = (share, frame)
    share, frame = best
    colour = np.zeros((*frame.motion_labels.shape, 3), np.uint8)
    for motion_id, bgr in MOTION_COLOURS.items():
        colour[frame.motion_labels == motion_id] = bgr
    gray = cv2.cvtColor(frame.gray, cv2.COLOR_GRAY2BGR)
    cv2.imwrite(str(path), np.hstack([gray, np.full((frame.gray.shape[0], 8, 3), 255, np.uint8), colour]))
    print(f"figure: t = {frame.t_s:.2f} s, moving share {share:.2f} -> {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--figure", type=Path, default=None)
    args = parser.parse_args()
    for motion in ("handheld", "car", "mav"):
        for distortion in ("radtan", "none"):
            print(f"render {motion:8s} {distortion:6s}: {render_fps(motion, distortion, args.frames):5.1f} frames/s")
    fps, bytes_per_s = sequence_rate(args.frames / 20)
    print(f"vio synth end to end: {fps:.1f} frames/s, {bytes_per_s / 1e6:.2f} MB per sequence-second")
    if args.figure:
        save_figure(args.figure)


if __name__ == "__main__":
    main()
