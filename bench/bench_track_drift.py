"""How far KLT tracks drift from the true image of their point, and how well descriptor verification sees it.

Runs the frontend (packaged or given MD-Net weights, gyro rotation prior from ground truth) on a synthetic dynamic
street, re-renders each frame to get the truth: every static track's point is taken from the depth at its first
observation and projected with the true poses. At each descriptor check it records the track's error (pixels), age
and whether the point is occluded, and the MD-Net descriptor's L2 distance to the track's last check and to its
first observation. Prints the error by age and the ROC AUC of each distance for "error > 2 px or occluded"
(0.5 = blind).

Run: `python bench/bench_track_drift.py [--seed 7] [--duration 12] [--preset cpu] [--scale S] [--weights FILE]`
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.stats import rankdata

from mdvio.datasets.synthetic.scene import SyntheticScene
from mdvio.datasets.synthetic.sequence import SynthConfig, camera_stamps_ns, make_scene
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.frontend import Frontend, build_frontend
from mdvio.tunables import replaced

STATIC_LABEL = 2
BAD_ERROR_PX = 2.0


class DriftProbe:
    """Wraps a frontend's descriptor distance to record, at every check, each track's true error and distances."""

    def __init__(self, frontend: Frontend, scene: SyntheticScene) -> None:
        self.frontend, self.scene = frontend, scene
        self.points_W: dict[int, np.ndarray] = {}
        self.first_desc: dict[int, np.ndarray] = {}
        self.last_desc: dict[int, np.ndarray] = {}
        self.rows: list[tuple[float, ...]] = []
        self.frame = None
        self._distance = frontend.descriptor.distance
        frontend.descriptor.distance = self._checked

    def _checked(self, desc: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """The frontend's own distance, after noting each static track's truth."""
        tracks, cam = self.frontend.tracks, self.scene.camera
        T_C_W = np.linalg.inv(self.frame.T_W_C)
        for i, track_id in enumerate(tracks.ids.tolist()):
            p_W = self.points_W.get(track_id)
            if p_W is None:
                continue
            p_C = T_C_W[:3, :3] @ p_W + T_C_W[:3, 3]
            if p_C[2] < 0.3:
                continue
            uv = cam.project(p_C[None])[0]
            col, row = int(round(uv[0])), int(round(uv[1]))
            hidden = not (0 <= col < cam.width and 0 <= row < cam.height) or self.frame.depth[row, col] < 0.97 * p_C[2]
            d_first = float(np.linalg.norm(desc[i] - self.first_desc[track_id]))
            d_last = float(np.linalg.norm(desc[i] - self.last_desc[track_id]))
            self.last_desc[track_id] = desc[i].copy()
            error = float(np.linalg.norm(tracks.uv[i] - uv))
            self.rows.append((tracks.age[i], error, hidden, d_last, d_first))
        return self._distance(desc, reference)

    def step(self, t_ns: int, image: np.ndarray, frame, R_Ccur_Cprev: np.ndarray | None) -> None:
        """Process one frame and remember the true point of each new static track."""
        self.frame = frame
        before = set(self.frontend.tracks.ids.tolist())
        self.frontend.process(t_ns, image, R_Ccur_Cprev)
        tracks, cam = self.frontend.tracks, self.scene.camera
        new = np.array([i for i, t in enumerate(tracks.ids.tolist()) if t not in before], int)
        if not len(new):
            return
        p_W = self.scene.points_W(frame, tracks.uv[new])
        pix = np.clip(np.round(tracks.uv[new]).astype(int), 0, [cam.width - 1, cam.height - 1])
        static = frame.motion_labels[pix[:, 1], pix[:, 0]] == STATIC_LABEL
        for j, i in enumerate(new):
            if static[j] and np.isfinite(p_W[j]).all():
                self.points_W[int(tracks.ids[i])] = p_W[j]
                self.first_desc[int(tracks.ids[i])] = tracks.desc[i].copy()
                self.last_desc[int(tracks.ids[i])] = tracks.desc[i].copy()


def roc_auc(score: np.ndarray, positive: np.ndarray) -> float:
    """Probability that a random positive scores above a random negative (ties count half)."""
    ranks = rankdata(score)
    n_pos = int(positive.sum())
    n_neg = len(score) - n_pos
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / max(n_pos * n_neg, 1))


def summarize(rows: np.ndarray) -> dict:
    """Error by track age and the AUC of each verification distance."""
    age, error, hidden, d_last, d_first = rows.T
    bad = (error > BAD_ERROR_PX) | (hidden > 0)
    by_age = {}
    for lo, hi in [(0, 10), (10, 30), (30, 60), (60, 10**6)]:
        m = (age >= lo) & (age < hi)
        if m.any():
            by_age[f"{lo}-{hi if hi < 10**6 else ''}"] = {
                "checks": int(m.sum()),
                "error_median_px": round(float(np.median(error[m])), 2),
                "error_p90_px": round(float(np.percentile(error[m], 90)), 2),
                "bad_share": round(float(bad[m].mean()), 3),
            }
    return {
        "checks": len(rows),
        "bad_share": round(float(bad.mean()), 3),
        "error_by_age_frames": by_age,
        "auc_distance_to_last_check": round(roc_auc(d_last, bad), 3),
        "auc_distance_to_first": round(roc_auc(d_first, bad), 3),
        "auc_age": round(roc_auc(age, bad), 3),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--duration", type=float, default=12.0)
    parser.add_argument("--preset", default=None, help="MD-Net preset of the packaged weights (default: default)")
    parser.add_argument("--weights", default=None)
    parser.add_argument("--scale", type=float, default=None, help="MD-Net input scale (default: the weights')")
    args = parser.parse_args()
    synth = SynthConfig("dynamic", seed=args.seed, duration_s=args.duration, static_start_s=1.0, cityscapes_every=0)
    scene = make_scene(synth)
    net = {"preset": args.preset} if args.preset else {}
    classification = {"classifier": "mdnet", "weights": args.weights, "input_scale": args.scale, **net}
    frontend = build_frontend(scene.camera, replaced(FrontendConfig(), classification=classification))
    probe = DriftProbe(frontend, scene)
    previous = None
    for t_ns in camera_stamps_ns(synth.resolved_duration_s(), synth.camera_rate_hz, synth.t0_ns):
        frame = scene.render((int(t_ns) - synth.t0_ns) * 1e-9)
        prior = None if previous is None else frame.T_W_C[:3, :3].T @ previous.T_W_C[:3, :3]
        probe.step(int(t_ns), frame.gray, frame, prior)
        previous = frame
    print(json.dumps(summarize(np.array(probe.rows, float)), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
