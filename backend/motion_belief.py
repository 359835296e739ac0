"""The per-track motion belief: MD-Net's looks as the prior, the track's geometry as the evidence.

A track's belief of being static is a log-odds sum,

    L = logit(1 - P(moving))  +  E,        E <- decay * E + weight * clip(LLR, -clip, trust_clip)  at each test,

where P(moving) is the frontend's current (time-smoothed) class probability of the track, clipped away from 0 and
1 so that no look is certain, and LLR the geometric test of `backend.motion_evidence` (plus a fixed penalty for
each observation the smoother's outlier gate rejected). Tests of consecutive keyframes share most of their
observations, so each counts for `weight` of an independent one; `decay` lets new evidence overturn old (a parked
car that drives off). Trust is earned more slowly than it is lost (`trust_clip` < `clip`), and only by tracks
seen with parallax (`backend.motion_evidence`): a mover going the camera's way fits a static point farther away,
and one admitted mover costs more than a parked car kept out a little longer. A track enters the smoother when
`sigmoid(L) >= admit_at` and leaves it when it falls below `evict_below` (the estimator removes its factor from
the window when its evidence, not its looks, took it out). With no evidence yet (before the smoother starts, or a track
seen in too few keyframes) the prior decides alone, as the appearance-only filter did: a parked car is out until
its geometry earns it a place, a moving billboard that looks like a façade is in until its geometry evicts it.
"""

from __future__ import annotations

import numpy as np

from mdvio.backend.config import MotionConfig
from mdvio.classes import MOVING


def _logit(p: float | np.ndarray) -> np.ndarray:
    p = np.asarray(p, float)
    return np.log(p) - np.log1p(-p)


class MotionBelief:
    """The beliefs of the live tracks; `admit` gates a frame's tracks, `update` folds in a keyframe's tests."""

    def __init__(self, config: MotionConfig) -> None:
        self.config = config
        self.evidence: dict[int, float] = {}  # track -> E (log-odds)
        self.admitted: set[int] = set()
        self._admit_logit = float(_logit(config.admit_at))
        self._evict_logit = float(_logit(config.evict_below)) if config.evict_below > 0 else -np.inf
        self.n_admitted_late = 0  # tracks that entered only after their prior alone kept them out
        self.n_evicted = 0

    def prior_logit(self, class_probs: np.ndarray | None, n: int) -> np.ndarray:
        """`(n,)` the prior log-odds of static from `(n, 3)` class probabilities (None: no classifier)."""
        cfg = self.config
        if class_probs is None:
            return np.full(n, float(_logit(cfg.prior_without_classifier)))
        p_static = np.clip(1.0 - class_probs[:, MOVING], cfg.prior_clip, 1.0 - cfg.prior_clip)
        return _logit(p_static)

    def _gate(self, track_ids: np.ndarray, prior: np.ndarray) -> np.ndarray:
        e = np.array([self.evidence.get(int(t), 0.0) for t in track_ids.tolist()])
        was = np.array([t in self.admitted for t in track_ids.tolist()], bool)
        return prior + e >= np.where(was, self._evict_logit, self._admit_logit)

    def gate(self, track_ids: np.ndarray, class_probs: np.ndarray | None) -> np.ndarray:
        """`(N,)` bool: the tracks that are (or would now be) admitted; changes nothing."""
        return self._gate(track_ids, self.prior_logit(class_probs, len(track_ids)))

    def admit(self, track_ids: np.ndarray, class_probs: np.ndarray | None) -> tuple[np.ndarray, list[int], list[int]]:
        """Which of a frame's tracks the smoother uses: `(N,)` bool, and the ids that just entered and just left
        (the admitted set follows)."""
        prior = self.prior_logit(class_probs, len(track_ids))
        keep = self._gate(track_ids, prior)
        looks_static = prior >= self._admit_logit
        entered, left = [], []
        for tid, now, looks in zip(track_ids.tolist(), keep.tolist(), looks_static.tolist(), strict=True):
            was = tid in self.admitted
            if now and not was:
                self.admitted.add(tid)
                entered.append(tid)
                self.n_admitted_late += not looks
            elif was and not now:
                self.admitted.discard(tid)
                left.append(tid)
                self.n_evicted += 1
        return keep, entered, left

    def update(self, track_ids: np.ndarray, llr: np.ndarray) -> None:
        """Fold one keyframe's test results (`track_ids (M,)`, `llr (M,)`, static over moving) into the beliefs."""
        cfg = self.config
        step = cfg.evidence_weight * np.clip(llr, -cfg.evidence_clip, cfg.trust_clip)
        for tid, s in zip(track_ids.tolist(), step, strict=True):
            self.evidence[tid] = cfg.evidence_decay * self.evidence.get(tid, 0.0) + float(s)

    def penalise(self, track_ids: list[int], n_rejected: list[int]) -> None:
        """The smoother's gate rejected `n_rejected[i]` observations of `track_ids[i]`: evidence of motion."""
        for tid, n in zip(track_ids, n_rejected, strict=True):
            self.evidence[tid] = self.evidence.get(tid, 0.0) - self.config.outlier_penalty * n

    def forget_except(self, live: set[int]) -> None:
        """Drop the beliefs of tracks outside `live` (lost by the frontend and gone from the window)."""
        for tid in [t for t in self.evidence if t not in live]:
            del self.evidence[tid]
        self.admitted &= live

    def summary(self) -> dict:
        """For report.json: tracks admitted on evidence against their looks, and evicted."""
        return {"admitted_on_evidence": self.n_admitted_late, "evicted": self.n_evicted}
