"""The trajectory type of the evaluation code: timestamps, positions and (optionally) orientations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Trajectory:
    """Poses `T_W_B` over time.

    `t_s (N,)` seconds, `p (N, 3)` positions in metres, `R (N, 3, 3)` rotation matrices or None for
    position-only ground truth (RTK/GPS).
    """

    t_s: np.ndarray
    p: np.ndarray
    R: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.t_s = np.asarray(self.t_s, dtype=float)
        self.p = np.asarray(self.p, dtype=float).reshape(-1, 3)
        if self.R is not None:
            self.R = np.asarray(self.R, dtype=float).reshape(-1, 3, 3)

    @classmethod
    def from_T(cls, t_s: np.ndarray, T_W_B: np.ndarray) -> Trajectory:
        """From 4x4 poses `T_W_B (N, 4, 4)`."""
        T_W_B = np.asarray(T_W_B, dtype=float).reshape(-1, 4, 4)
        return cls(t_s, T_W_B[:, :3, 3].copy(), T_W_B[:, :3, :3].copy())

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def has_orientation(self) -> bool:
        """True unless the trajectory is position-only."""
        return self.R is not None

    def subset(self, idx: np.ndarray) -> Trajectory:
        """The poses at indices `idx`."""
        return Trajectory(self.t_s[idx], self.p[idx], None if self.R is None else self.R[idx])

    def as_T(self) -> np.ndarray:
        """4x4 poses `(N, 4, 4)`; identity rotation where the trajectory has none."""
        T = np.tile(np.eye(4), (len(self), 1, 1))
        T[:, :3, 3] = self.p
        if self.R is not None:
            T[:, :3, :3] = self.R
        return T

    def transformed(self, s: float, R: np.ndarray, t: np.ndarray) -> Trajectory:
        """The trajectory mapped by the similarity `x -> s R x + t` (orientations rotated by R)."""
        p = s * self.p @ R.T + t
        rot = None if self.R is None else np.einsum("ij,njk->nik", R, self.R)
        return Trajectory(self.t_s.copy(), p, rot)

    def path_length(self) -> float:
        """Sum of the distances between consecutive positions, metres."""
        return float(np.linalg.norm(np.diff(self.p, axis=0), axis=1).sum()) if len(self) > 1 else 0.0
