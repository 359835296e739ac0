"""The geometric half of the motion belief: is a track's image path what one static point gives at the
smoother's camera poses?

At every keyframe each track seen in at least `min_keyframes` keyframes of the window is tested over its newest
`max_keyframes` observations. The static hypothesis is the better of two fits: the DLT point (in front of every
camera) and a point at infinity (the mean world-frame bearing, which is what a camera that only rotates, or barely
moves, can say). Its residuals are scored under a Gaussian scale mixture: static observations scatter with
`sigma_px`, a mover's with `moving_scale` times that, so the log-likelihood ratio of static over moving for `n`
observations with squared residual sum `S` (px^2) is

    LLR = dof * ln(k) - S / 2 * (1 - 1 / k^2) / sigma^2,     dof = 2n - 3,   k = moving_scale,

positive for a track whose residuals sit at the noise, negative once its RMS exceeds about 1.7 sigma (k = 4).
A mover that slides along its epipolar lines fits two views at some wrong depth, but not three or more once the
camera's speed or the mover's changes; a mover in front of a camera that only turns never fits the point at
infinity. A mover going the camera's way at a steady pace fits a static point farther away, seen with little
parallax: a track's fit counts for it only when its rays spread over `trust_min_parallax_px` (a misfit always
counts against it), or when the camera stayed within `trust_still_baseline_m` over the test (standing or only
turning): a mover fits a static point only by going along the camera's path, so a standing camera leaves none a
fit. One creeping within the bound leaves a mover going against it, which fits a point a few decimetres away with
its rays spread: the parallax rule's hole too (`docs/experiments/motion_belief.md`). `bench/bench_motion_belief.py`
scores the test on the synthetic streets' motion truth.
"""

from __future__ import annotations

import numpy as np

from mdvio.backend.config import MotionConfig
from mdvio.backend.triangulation import parallax_rad, reprojection_errors, triangulate_dlt


def static_log_likelihood_ratio(
    T_C_W: np.ndarray, xy: np.ndarray, mask: np.ndarray, focal_px: float, config: MotionConfig
) -> np.ndarray:
    """`(T,)` log-likelihood ratio, static over moving, of each track's observations (see the module docstring).

    `T_C_W (T, K, 4, 4)` camera poses, `xy (T, K, 2)` normalised observations, `mask (T, K)` the valid slots
    (at least 2 per track; slot 0 valid)."""
    n = mask.sum(axis=1)
    # the point at infinity: the mean world-frame bearing, projected back into every camera
    f = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
    f /= np.linalg.norm(f, axis=-1, keepdims=True)
    R_C_W = T_C_W[..., :3, :3]
    bearings = np.einsum("tkji,tkj->tki", R_C_W, f) * mask[..., None]
    d = bearings.sum(axis=1)
    d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    d_C = np.einsum("tkij,tj->tki", R_C_W, d)
    ahead = d_C[..., 2] > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        err_inf = np.linalg.norm(d_C[..., :2] / d_C[..., 2:] - xy, axis=-1)
    err_inf = np.where(ahead, err_inf, np.inf)
    sse_inf = np.where(mask, err_inf**2, 0.0).sum(axis=1)
    # the finite point, where the DLT is defined and lies in front of every camera that saw it
    p_W, ok = triangulate_dlt(T_C_W, xy, mask)
    err_dlt, z = reprojection_errors(T_C_W, xy, p_W)
    ok &= np.all((z > 0) | ~mask, axis=1)
    sse_dlt = np.where(ok, np.where(mask, err_dlt**2, 0.0).sum(axis=1), np.inf)
    sse_px2 = np.minimum(sse_inf, sse_dlt) * focal_px**2
    k, sigma2 = config.moving_scale, config.sigma_px**2
    dof = np.maximum(2 * n - 3, 1)
    llr = dof * np.log(k) - 0.5 * sse_px2 * (1.0 - 1.0 / k**2) / sigma2
    return np.where(np.isfinite(llr), llr, -np.inf)


class TrackMotionTest:
    """Every track's keyframe observations in the window, admitted to the smoother or not, and the test of them.

    `T_B_C`: the (left) camera in the body frame; `focal_px`: its focal length (turns normalised residuals into px).
    """

    def __init__(self, T_B_C: np.ndarray, focal_px: float, config: MotionConfig) -> None:
        self.T_B_C = np.asarray(T_B_C, float)
        self.focal_px = float(focal_px)
        self.config = config
        self.obs: dict[int, dict[int, np.ndarray]] = {}  # track -> keyframe -> xy (2,)

    def add(self, keyframe: int, track_ids: np.ndarray, xy: np.ndarray) -> None:
        """What keyframe `keyframe` saw: `track_ids (N,)` and normalised `xy (N, 2)`."""
        for tid, p in zip(track_ids.tolist(), np.asarray(xy, float), strict=True):
            self.obs.setdefault(int(tid), {})[keyframe] = p

    def drop_before(self, keyframe: int) -> None:
        """Forget observations of keyframes older than `keyframe` (left the window), and tracks with none left."""
        for tid in list(self.obs):
            kept = {k: p for k, p in self.obs[tid].items() if k >= keyframe}
            if kept:
                self.obs[tid] = kept
            else:
                del self.obs[tid]

    def history(self, track_id: int) -> dict[int, np.ndarray]:
        """The track's observations by keyframe (empty for an unknown track)."""
        return dict(self.obs.get(int(track_id), {}))

    def score(self, T_W_B: dict[int, np.ndarray], track_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Test the tracks `track_ids` that have enough keyframes with a pose in `T_W_B` (keyframe -> 4x4 body
        pose); returns the tested ids `(M,)` and their log-likelihood ratios `(M,)`, static over moving."""
        cfg = self.config
        rows: list[tuple[int, list[int]]] = []
        for tid in track_ids.tolist():
            ks = sorted(k for k in self.obs.get(int(tid), {}) if k in T_W_B)[-cfg.max_keyframes :]
            if len(ks) >= cfg.min_keyframes:
                rows.append((int(tid), ks))
        if not rows:
            return np.zeros(0, np.int64), np.zeros(0)
        T_C_W = {k: np.linalg.inv(T @ self.T_B_C) for k, T in T_W_B.items()}
        K = max(len(ks) for _, ks in rows)
        poses = np.tile(np.eye(4), (len(rows), K, 1, 1))
        xy = np.zeros((len(rows), K, 2))
        mask = np.zeros((len(rows), K), bool)
        for i, (tid, ks) in enumerate(rows):
            poses[i, : len(ks)] = [T_C_W[k] for k in ks]
            xy[i, : len(ks)] = [self.obs[tid][k] for k in ks]
            mask[i, : len(ks)] = True
        llr = static_log_likelihood_ratio(poses, xy, mask, self.focal_px, cfg)
        parallax_px = parallax_rad(np.swapaxes(poses[..., :3, :3], -1, -2), xy, mask) * self.focal_px
        # a camera that stays put (or only turns) leaves movers no static fit (module docstring)
        centres = -np.einsum("tkji,tkj->tki", poses[..., :3, :3], poses[..., :3, 3])
        baseline_m = np.where(mask, np.linalg.norm(centres - centres[:, :1], axis=-1), 0.0).max(axis=1)
        still = (baseline_m <= cfg.trust_still_baseline_m) & (cfg.trust_still_baseline_m > 0)
        trusted = (parallax_px >= cfg.trust_min_parallax_px) | still
        llr = np.where(trusted, llr, np.minimum(llr, 0.0))
        return np.array([tid for tid, _ in rows], np.int64), llr
