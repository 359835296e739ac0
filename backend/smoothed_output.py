"""The estimator's outputs as `StateEstimate`s, and the queue of fixed-lag smoothed keyframe estimates.

A keyframe is published causally when it is added; its smoothed estimate is its window value when it leaves the
window (or when the window is reset or the input ends), queued here until `pop` hands it out."""

from __future__ import annotations

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from mdvio.types import StateEstimate


def state_estimate(
    t_ns: int, nav: gtsam.NavState, bias: gtsam.imuBias.ConstantBias, is_keyframe: bool
) -> StateEstimate:
    """A `StateEstimate` from a GTSAM nav state and bias (arrays copied out of GTSAM)."""
    return StateEstimate(
        t_ns=int(t_ns),
        T_W_B=nav.pose().matrix(),
        v_W=np.asarray(nav.velocity(), float).copy(),
        bias_gyro=np.asarray(bias.gyroscope(), float).copy(),
        bias_accel=np.asarray(bias.accelerometer(), float).copy(),
        is_keyframe=is_keyframe,
    )


def window_estimate(estimate: gtsam.Values, k: int, t_ns: int) -> StateEstimate:
    """Keyframe `k`'s state (at `t_ns`) as the window's `estimate` holds it."""
    nav = gtsam.NavState(estimate.atPose3(X(k)), estimate.atVector(V(k)))
    return state_estimate(t_ns, nav, estimate.atConstantBias(B(k)), True)


class SmoothedOutput:
    """Published keyframes awaiting their smoothed estimate, and the smoothed estimates not yet popped."""

    def __init__(self) -> None:
        self.published_kf_ns: dict[int, int] = {}  # keyframes given out causally, not yet as smoothed -> stamp
        self.smoothed: list[StateEstimate] = []  # smoothed keyframe estimates not yet popped
        self.n_smoothed = 0

    def publish(self, k: int, t_ns: int) -> None:
        """Keyframe `k` (at `t_ns`) went out causally: it is owed a smoothed estimate."""
        self.published_kf_ns[k] = t_ns

    def release(self, keyframes: list[int], estimate: gtsam.Values) -> None:
        """Queue the current estimates of these published keyframes as their smoothed ones (once each)."""
        for k in sorted(keyframes):
            t_ns = self.published_kf_ns.pop(k, None)
            if t_ns is not None and estimate.exists(X(k)):
                self.smoothed.append(window_estimate(estimate, k, t_ns))
                self.n_smoothed += 1

    def release_all(self, estimate: gtsam.Values) -> None:
        """Queue every published keyframe's current estimate: the window ends (reset or end of input)."""
        self.release(list(self.published_kf_ns), estimate)

    def forget(self) -> None:
        """The window diverged: its keyframes get no smoothed estimate (it is what diverged)."""
        self.published_kf_ns.clear()

    def pop(self) -> list[StateEstimate]:
        """The queued smoothed estimates, in time order; the queue is emptied."""
        out, self.smoothed = self.smoothed, []
        return out
