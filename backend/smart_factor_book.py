"""Explicit bookkeeping of the smart projection factors in the smoother.

Which track has a factor, which keyframes it covers, and its index in the smoother's graph. Every update, a
factor whose observation set changed (a new keyframe saw the track, or a keyframe left the window) is removed by
index (`factorsToRemove`) and rebuilt, so no smart factor ever references a marginalised pose (gtsam issue 1976).

A factor about to lose a keyframe to marginalisation is not shortened, though: dropping the leaving keyframe's
observations throws away what the track said about it, and the window then drifts (the slow test
`tests/backend/test_synthetic_tracks.py::test_tracks_leaving_the_window_keep_their_information`). Its track becomes a
landmark variable `L(track)` with one Huber projection factor per observation, later ones included; the smoother
marginalises the keyframe with its factors, and the landmark once its newest observation leaves. Only a
well-conditioned (enough parallax) and settled (small error at the current poses) track becomes a landmark; the
others are shortened as before. A landmark rather than a factor frozen into its linearisation
(`LinearContainerFactor`): that stays linear around poses that later move (`bench/bench_backend_seeds.py`).

With a second camera (`T_B_C1`, stereo), an observation is a slot `(keyframe, camera)` and each factor is a
`SmartProjectionRigFactor` over the two-camera rig: the right image gives a new track its depth at once.

The robust loss is a truncated quadratic, not Huber or Cauchy: GTSAM's smart factors take only an isotropic noise
model (`SmartFactorBase: needs isotropic`), so no m-estimator can wrap them. Instead every observation of a
changed track is re-gated at each keyframe against the DLT point at the current poses (dropped beyond
`outlier_threshold_px`), and inside the solver GTSAM's dynamic outlier rejection zeroes a factor whose error
exceeds 3x that. Both are needed: without the in-solver rejection, runs with outliers diverge
(`bench/bench_backend_seeds.py --outliers 0.05`). The landmarks' projection factors and the start's bundle
adjustment (`backend.init_structure`) use Huber.

A camera that only turns has no parallax: no track triangulates, and the window would hold no visual factor at
all. When at least `no_parallax_share` of the tracks fit a point at infinity (every observation within the outlier
threshold of the track's mean world bearing, and, to enter the state, a finite point fitting them not much better:
`INFINITY_FIT_RATIO`), the window has no parallax (`no_parallax`): the tracks within that threshold and the ones
short of `min_parallax_px` become smart factors with GTSAM's HANDLE_INFINITY degeneracy mode instead: a point at
infinity, which constrains the cameras' rotations only. They are gated like the rest, against their mean world bearing
instead of a DLT point, and leave the window as landmarks far out (`_far_landmarks`). The state switches on after
half a second of such windows and off after half a second without. Only while the camera turns
(`no_parallax_min_turn_deg` over the window) and the body is not known to stand still: a zero-velocity prior holds
a still body, and a still camera's tracks all fit a point at infinity.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import SupportsIndex, SupportsInt

import gtsam
import numpy as np
from gtsam.symbol_shorthand import L, X

from mdvio.backend.config import VisionConfig
from mdvio.backend.triangulation import (
    bearings_W,
    direction_errors,
    parallax_rad,
    reprojection_errors,
    triangulate_dlt,
)

Slot = tuple[int, int]  # (keyframe index, camera: 0 left / mono, 1 right)
Stamps = dict[SupportsInt | SupportsIndex, float]  # key -> time (s), as gtsam's FixedLagSmoother.update takes them
# a track at infinity that leaves the window lives on as a landmark this far out: the lever arm between the IMU
# and a camera turning about its centre moves the camera by centimetres, well under a pixel of parallax there
FAR_LANDMARK_M = 1000.0
# a young track fits a point at infinity whatever the motion (right after a start, every track is young), and a
# handful of tracks says little about the window
NO_PARALLAX_MIN_KEYFRAMES = 5
NO_PARALLAX_MIN_TRACKS = 10
# half a second of keyframes, on and off: a body setting off slowly from rest turns with little parallax for a moment,
# and the streets' estimates are better left alone then (`bench/bench_pipeline_seeds.py`); a turning camera slowing
# at the end of a pan looks so for a moment too, and its window should keep its points at infinity
NO_PARALLAX_MIN_PLANS = 5
# a track fits a point at infinity when its observations do within the outlier threshold and a finite point does not
# fit them much better: noise alone leaves the two fits about equal (a point has one more degree of freedom), a little
# true parallax under tracks less noisy than it makes the infinity fit many times worse (a slow start from rest, the
# slow test `test_tracks_leaving_the_window_keep_their_information`); the floor stands for the tracker's noise. It
# guards the way into the no-parallax state, not the way out: once in it, the window's positions are dead reckoning,
# and their made-up baseline (metres, on the 60 s real footage of `bench/make_rotation_footage.py`) lets a finite
# point fit real images' tracks better and would turn the state off while the camera only turns (docs/results.md)
INFINITY_FIT_RATIO = 2.0
INFINITY_FIT_FLOOR_PX = 0.1


def _turn_deg(T_C_W: dict[Slot, np.ndarray]) -> float:
    """The largest rotation (deg) between the first camera pose of `T_C_W` and the others."""
    R = np.stack([T[:3, :3] for T in T_C_W.values()])
    cos = (np.einsum("ij,kij->k", R[0], R) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max())


@dataclass
class TrackRecord:
    """One track: its keyframe observations per camera, the ones rejected as outliers, and its factor."""

    obs: dict[int, np.ndarray] = field(default_factory=dict)  # keyframe index -> xy (2,), camera 0
    obs_right: dict[int, np.ndarray] = field(default_factory=dict)  # keyframe index -> xy (2,), camera 1
    outliers: set[Slot] = field(default_factory=set)
    factor_index: int | None = None
    factor_slots: tuple[Slot, ...] = ()  # sorted: the first slot is the oldest keyframe's camera 0
    dirty: bool = True  # observations changed since the last plan
    landmark: bool = False  # the track lives on as landmark variable L(track id) with projection factors
    at_infinity: bool = False  # its factor treats the point as at infinity (a window without parallax)

    def xy(self, slot: Slot) -> np.ndarray:
        """The observation of `slot`."""
        return self.obs[slot[0]] if slot[1] == 0 else self.obs_right[slot[0]]


@dataclass
class GraphEdits:
    """What the book asks one smoother update to add and remove; the estimator applies it to its own graph.

    The book builds these in containers of its own, never in the estimator's, so the estimator edits its update in
    one place. It must add `factors` in their order: the solver's result depends on factor order."""

    factors: gtsam.NonlinearFactorGraph = field(default_factory=gtsam.NonlinearFactorGraph)
    values: gtsam.Values = field(default_factory=gtsam.Values)
    stamps: Stamps = field(default_factory=dict)  # key -> time (s); overrides an earlier edit's stamp of a key
    remove_indices: list[int] = field(default_factory=list)  # smoother indices of the factors to remove


@dataclass
class FactorPlan:
    """What one smoother update changes: new factors (in graph order), their tracks, and indices to remove."""

    graph: gtsam.NonlinearFactorGraph
    track_ids: list[int]
    remove_indices: list[int]
    removed_tracks: list[int]


class SmartFactorBook:
    """Keeps one smart factor per usable track, covering only keyframes still in the window."""

    def __init__(
        self, T_B_C: np.ndarray, focal_px: float, config: VisionConfig, T_B_C1: np.ndarray | None = None
    ) -> None:
        """`focal_px`: the camera's focal length, px (calibration): the pixel tunables over it are normalised."""
        self.config, self.focal_px = config, focal_px
        self.T_B_C = np.asarray(T_B_C, dtype=float)
        self.T_B_Cs = [self.T_B_C] + ([] if T_B_C1 is None else [np.asarray(T_B_C1, dtype=float)])
        self.calibration = gtsam.Cal3_S2(1.0, 1.0, 0.0, 0.0, 0.0)  # normalised coordinates
        self.body_P_sensors = [gtsam.Pose3(T) for T in self.T_B_Cs]
        self.rig = None
        if T_B_C1 is not None:
            self.rig = gtsam.CameraSetPinholePoseCal3_S2()
            for T in self.T_B_Cs:
                self.rig.push_back(gtsam.PinholePoseCal3_S2(gtsam.Pose3(T), self.calibration))
        self.noise = gtsam.noiseModel.Isotropic.Sigma(2, config.pixel_sigma_px / focal_px)
        huber = gtsam.noiseModel.mEstimator.Huber.Create(config.outlier_threshold_px / config.pixel_sigma_px)
        self.robust_noise = gtsam.noiseModel.Robust.Create(huber, self.noise)
        self.params = self._smart_params(config, focal_px, gtsam.DegeneracyMode.ZERO_ON_DEGENERACY)
        self.params_infinity = self._smart_params(config, focal_px, gtsam.DegeneracyMode.HANDLE_INFINITY)
        # every point of such a factor is "far": GTSAM's own triangulation of near-parallel rays would otherwise
        # find a point at some noise-made depth, whose ill-conditioned Schur complement breaks the solve
        self.params_infinity.setLandmarkDistanceThreshold(1e-6)
        self.no_parallax = False  # whether the last plan found the window without parallax
        self._no_parallax_plans = 0  # the no-parallax trigger's count (`_usable_slots`)
        self._no_parallax_on = False
        self.far_landmarks: set[int] = set()  # tracks living on as landmarks far out (`_far_landmarks`)
        self.tracks: dict[int, TrackRecord] = {}
        self.n_outliers = 0
        self.n_landmarks = 0  # tracks that became landmark variables when their oldest keyframe left the window
        self.rejected: dict[int, int] = {}  # track -> observations the gates rejected, since `pop_rejected`

    @staticmethod
    def _smart_params(config: VisionConfig, focal_px: float, mode: gtsam.DegeneracyMode) -> gtsam.SmartProjectionParams:
        params = gtsam.SmartProjectionParams(linMode=gtsam.LinearizationMode.HESSIAN, degMode=mode)
        # Tolerances are in the measurement's units: normalised here, so scale px by 1/focal.
        params.setRankTolerance(config.rank_tolerance_px / focal_px)
        params.setLandmarkDistanceThreshold(config.landmark_max_distance_m)
        params.setDynamicOutlierRejectionThreshold(3.0 * config.outlier_threshold_px / focal_px)
        return params

    def add_observations(
        self, keyframe: int, track_ids: np.ndarray, xy: np.ndarray, xy_right: np.ndarray | None = None
    ) -> None:
        """Record what keyframe `keyframe` saw: `track_ids (N,)`, normalised `xy (N, 2)` and, with stereo, the
        right camera's `xy_right (N, 2)` (NaN where a track was not matched)."""
        xy = np.asarray(xy, dtype=float)
        right = np.full_like(xy, np.nan) if xy_right is None or self.rig is None else np.asarray(xy_right, float)
        budget = self.config.max_tracks_per_keyframe
        if 0 < budget < len(track_ids):  # ids grow with time: the smallest are the longest-lived tracks
            keep = np.sort(np.argsort(track_ids, kind="stable")[:budget])
            track_ids, xy, right = track_ids[keep], xy[keep], right[keep]
        for tid, p, q in zip(track_ids.tolist(), xy, right, strict=True):
            rec = self.tracks.setdefault(int(tid), TrackRecord())
            rec.obs[keyframe] = p
            if np.isfinite(q).all():
                rec.obs_right[keyframe] = q
            rec.dirty = True

    def drop_keyframes_before(self, keyframe: int) -> None:
        """Forget observations of keyframes older than `keyframe` (about to be marginalised)."""
        for tid in list(self.tracks):
            rec = self.tracks[tid]
            for k in [k for k in rec.obs if k < keyframe]:
                del rec.obs[k]
                rec.obs_right.pop(k, None)
                rec.dirty = True
            rec.outliers = {slot for slot in rec.outliers if slot[0] >= keyframe}
            if not rec.obs and rec.factor_index is None and not rec.landmark:
                del self.tracks[tid]

    def landmark_leaving(self, keyframe: int, values: gtsam.Values, kf_t_s: dict[int, float]) -> GraphEdits:
        """Turn the factors covering a keyframe older than `keyframe` into landmarks.

        Args:
            keyframe: the oldest keyframe that stays in the window.
            values: the current estimate (read only): the poses the landmarks are triangulated at.
            kf_t_s: keyframe index -> time (s), to stamp each landmark with its newest keyframe's time.

        Returns:
            Per landmark, in track order: `L(track)` at the DLT point with its stamp, one projection factor per
            observation, and the index of the smart factor it replaces to remove. Empty when `keep_leaving_tracks`
            is off (those factors are then shortened by `plan`).
        """
        edits = GraphEdits()
        leaving = {
            t: r for t, r in self.tracks.items() if r.factor_index is not None and r.factor_slots[0][0] < keyframe
        }
        if not self.config.keep_leaving_tracks or not leaving:
            return edits
        recs = list(leaving.values())
        keyframes = {k for r in recs for k, _ in r.factor_slots}
        T_C_W = self._camera_poses({k: values.atPose3(X(k)).matrix() for k in keyframes})
        poses, xy, mask = self._padded([(r, r.factor_slots) for r in recs], T_C_W)
        p_W, ok = triangulate_dlt(poses, xy, mask)
        _, z = reprojection_errors(poses, xy, p_W)
        # Low parallax stays shortened: its depth is too poorly known to start a landmark from.
        parallax_px = parallax_rad(np.swapaxes(poses[..., :3, :3], -1, -2), xy, mask) * self.focal_px
        ok &= np.all((z > 0) | ~mask, axis=1) & (parallax_px >= self.config.keep_min_parallax_px)
        for (tid, rec), good, p in zip(leaving.items(), ok, p_W, strict=True):
            if not good or not self._settled(rec, values):
                continue
            self._to_landmark(tid, rec, p, kf_t_s, edits)
        self._far_landmarks([(t, r) for t, r in leaving.items() if r.at_infinity], T_C_W, kf_t_s, edits)
        self.n_landmarks += len(edits.remove_indices)
        return edits

    def window_points(self, values: gtsam.Values) -> np.ndarray:
        """`(N, 3)` world points of the window's tracks, for a viewer (read only, nothing changes): each landmark
        variable's estimate, and each smart factor's track triangulated (DLT) at the current poses, kept when in
        front of every camera that sees it. Points at infinity (and far landmarks standing in for them) have no
        position and are left out."""
        points = [
            np.asarray(values.atPoint3(L(tid)))
            for tid, rec in self.tracks.items()
            if rec.landmark and tid not in self.far_landmarks and values.exists(L(tid))
        ]
        recs = [r for r in self.tracks.values() if r.factor_index is not None and not r.at_infinity and r.factor_slots]
        keyframes = {k for r in recs for k, _ in r.factor_slots if values.exists(X(k))}
        recs = [r for r in recs if all(k in keyframes for k, _ in r.factor_slots)]
        if recs:
            T_C_W = self._camera_poses({k: values.atPose3(X(k)).matrix() for k in keyframes})
            poses, xy, mask = self._padded([(r, r.factor_slots) for r in recs], T_C_W)
            p_W, ok = triangulate_dlt(poses, xy, mask)
            _, z = reprojection_errors(poses, xy, p_W)
            ok &= np.all((z > 0) | ~mask, axis=1)
            points += list(p_W[ok])
        return np.array(points, float).reshape(-1, 3)

    def _far_landmarks(
        self,
        leaving: list[tuple[int, TrackRecord]],
        T_C_W: dict[Slot, np.ndarray],
        kf_t_s: dict[int, float],
        edits: GraphEdits,
    ) -> None:
        """Tracks at infinity leaving the window become landmarks too, `FAR_LANDMARK_M` along their mean bearing
        from the first camera, with a prior on that distance: what they say about the cameras' rotation then
        outlives the keyframe (shortened, only the gyro would carry the rotation across the window's edge)."""
        if not leaving:
            return
        poses, xy, mask = self._padded([(r, r.factor_slots) for _, r in leaving], T_C_W)
        R_W_C = np.swapaxes(poses[..., :3, :3], -1, -2)
        d = np.einsum("tki,tk->ti", bearings_W(R_W_C, xy), mask.astype(float))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        centre = -np.einsum("tij,tj->ti", R_W_C[:, 0], poses[:, 0, :3, 3])
        for (tid, rec), direction, c in zip(leaving, d, centre, strict=True):
            p_W = c + FAR_LANDMARK_M * direction
            cov = (0.1 * FAR_LANDMARK_M) ** 2 * np.outer(direction, direction)
            cov += FAR_LANDMARK_M**2 * (np.eye(3) - np.outer(direction, direction))
            prior = gtsam.PriorFactorPoint3(L(tid), p_W, gtsam.noiseModel.Gaussian.Covariance(cov))
            self._to_landmark(tid, rec, p_W, kf_t_s, edits, prior)
            rec.at_infinity = False
            self.far_landmarks.add(tid)

    def _to_landmark(
        self,
        tid: int,
        rec: TrackRecord,
        p_W: np.ndarray,
        kf_t_s: dict[int, float],
        edits: GraphEdits,
        prior: gtsam.NonlinearFactor | None = None,
    ) -> None:
        """Add to `edits` the track's landmark `L(tid)` at `p_W` (stamped with its newest keyframe's time), `prior`
        on it, a projection factor per observation, and the removal of its smart factor; the record is a landmark's
        from now on."""
        assert rec.factor_index is not None, "leaving holds only tracks with a factor"
        edits.values.insert(L(tid), gtsam.Point3(*p_W))
        edits.stamps[L(tid)] = max(kf_t_s.get(k, -np.inf) for k, _ in rec.factor_slots)
        if prior is not None:
            edits.factors.add(prior)
        for slot in rec.factor_slots:
            edits.factors.add(self._projection(rec.xy(slot), slot, tid))
        edits.remove_indices.append(rec.factor_index)
        rec.obs.clear()
        rec.obs_right.clear()
        rec.outliers.clear()
        rec.factor_index, rec.factor_slots, rec.dirty, rec.landmark = None, (), False, True

    def _settled(self, rec: TrackRecord, values: gtsam.Values) -> bool:
        """Whether the track's factor is small at `values`: an unsettled landmark drags the window's poses."""
        limit = self.config.keep_max_chi2_per_obs * 0.5 * len(rec.factor_slots)
        if not np.isfinite(limit):  # no settling test: skip building the factor
            return True
        return self._factor(rec, rec.factor_slots).error(values) <= limit

    def _projection(self, xy: np.ndarray, slot: Slot, tid: int) -> gtsam.NonlinearFactor:
        """Huber-robust projection factor of observation `xy` of slot `(keyframe, camera)` on landmark `L(tid)`."""
        return gtsam.GenericProjectionFactorCal3_S2(
            xy,
            self.robust_noise,
            X(slot[0]),
            L(tid),
            self.calibration,
            False,  # cheirality: a point behind the camera gives zero error, it does not throw
            False,
            self.body_P_sensors[slot[1]],
        )

    def extend_landmarks(
        self, keyframe: int, T_W_B: np.ndarray, estimate: gtsam.Values, made: gtsam.Values, t_s: float
    ) -> GraphEdits:
        """The observations of landmark tracks at `keyframe` become projection factors on `L(track)`, gated against
        the landmark's estimate. A track whose landmark has left the window starts over as a smart-factor track.

        Args:
            keyframe: the new keyframe.
            T_W_B: its body pose (4x4).
            estimate: the current estimate (read only).
            made: the landmarks made in this same update, not yet in `estimate` (`landmark_leaving`'s values; read
                only).
            t_s: the keyframe's time (s): each landmark it sees is restamped with it.

        Returns:
            The inlier observations' projection factors and their landmarks' new stamps.
        """
        edits = GraphEdits()
        seen: list[tuple[int, int, np.ndarray, np.ndarray]] = []  # (track, camera, xy, landmark point)
        for tid in [t for t, r in self.tracks.items() if r.landmark]:
            rec, key = self.tracks[tid], L(tid)
            if not (made.exists(key) or estimate.exists(key)):  # marginalised with its last keyframe
                rec.landmark = False
                self.far_landmarks.discard(tid)
                if not rec.obs:
                    del self.tracks[tid]
                continue
            if keyframe not in rec.obs:
                continue
            p_W = np.asarray(made.atPoint3(key) if made.exists(key) else estimate.atPoint3(key))
            views = ((0, rec.obs[keyframe]), (1, rec.obs_right.get(keyframe)))
            seen += [(tid, cam, xy, p_W) for cam, xy in views if xy is not None]
            rec.obs.clear()
            rec.obs_right.clear()
        if not seen:
            return edits
        # All of the keyframe's landmark observations gated in one batch, as `_usable_slots` gates the tracks.
        T_C_W = self._camera_poses({keyframe: T_W_B})
        poses = np.stack([T_C_W[(keyframe, cam)] for _, cam, _, _ in seen])[:, None]
        xy = np.stack([xy for _, _, xy, _ in seen])[:, None]
        err, z = reprojection_errors(poses, xy, np.stack([p for *_, p in seen]))
        inlier = (z[:, 0] > 0) & (err[:, 0] <= self.config.outlier_threshold_px / self.focal_px)
        self.n_outliers += int((~inlier).sum())
        for (tid, cam, obs_xy, _), good in zip(seen, inlier, strict=True):
            if good:
                edits.factors.add(self._projection(obs_xy, (keyframe, cam), tid))
                edits.stamps[L(tid)] = t_s
            else:
                self.rejected[tid] = self.rejected.get(tid, 0) + 1
        return edits

    def plan(self, T_W_B: dict[int, np.ndarray], moving: bool = False) -> FactorPlan:
        """The factor changes that bring the graph in line with the current observations.

        `T_W_B` maps keyframe index -> current body pose estimate (4x4), used to gate outliers and parallax.
        `moving`: the body is not known to stand still, so a window without parallax means a camera that turns
        (its tracks may then be points at infinity); a still body's zero-velocity prior needs no such help.
        """
        graph = gtsam.NonlinearFactorGraph()
        added, remove, removed_tracks = [], [], []
        dirty = [(tid, rec) for tid, rec in self.tracks.items() if rec.dirty and not rec.landmark]
        candidates = {tid: self._candidate_slots(rec, T_W_B) for tid, rec in dirty}
        n_outliers = {tid: len(rec.outliers) for tid, rec in dirty}
        wanted_of, at_infinity = self._usable_slots(
            [(tid, self.tracks[tid], ks) for tid, ks in candidates.items() if ks], self._camera_poses(T_W_B), moving
        )
        for tid, rec in dirty:
            if len(rec.outliers) > n_outliers[tid]:
                self.rejected[tid] = self.rejected.get(tid, 0) + len(rec.outliers) - n_outliers[tid]
        for tid, rec in dirty:
            rec.dirty = False
            wanted, infinite = wanted_of.get(tid, ()), tid in at_infinity
            if wanted == rec.factor_slots and infinite == rec.at_infinity:
                continue
            if rec.factor_index is not None:
                remove.append(rec.factor_index)
                removed_tracks.append(tid)
            rec.factor_slots, rec.at_infinity = wanted, infinite
            if wanted:
                graph.add(self._factor(rec, wanted))
                added.append(tid)
        return FactorPlan(graph, added, remove, removed_tracks)

    def commit(self, plan: FactorPlan, new_indices: list[int]) -> None:
        """Store the smoother's indices of the factors `plan` added (in the order they were added)."""
        for tid in plan.removed_tracks:
            self.tracks[tid].factor_index = None
        for tid, index in zip(plan.track_ids, new_indices, strict=True):
            self.tracks[tid].factor_index = int(index)
        for tid in [t for t, r in self.tracks.items() if not r.obs and r.factor_index is None and not r.landmark]:
            del self.tracks[tid]

    def pop_rejected(self) -> dict[int, int]:
        """Track -> how many of its observations the outlier gates rejected since the last call."""
        rejected, self.rejected = self.rejected, {}
        return rejected

    def evict(self, track_id: int) -> None:
        """The track moves: its observations are forgotten, so the next `plan` removes its factor (a landmark
        keeps the projection factors it has and gets no more)."""
        rec = self.tracks.get(int(track_id))
        if rec is None:
            return
        rec.obs.clear()
        rec.obs_right.clear()
        rec.outliers.clear()
        rec.dirty = True

    def forget_factors(self, keep_from_keyframe: int) -> None:
        """After a smoother reset: no factor exists any more, observations before the restart are useless."""
        for rec in self.tracks.values():
            rec.factor_index = None
            rec.factor_slots = ()
            rec.dirty = True
            rec.landmark = False
            rec.at_infinity = False
        self.far_landmarks.clear()
        self.drop_keyframes_before(keep_from_keyframe)

    @property
    def n_factors(self) -> int:
        """How many smart factors are in the graph now."""
        return sum(r.factor_index is not None for r in self.tracks.values())

    def _factor(self, rec: TrackRecord, slots: tuple[Slot, ...]) -> gtsam.NonlinearFactor:
        params = self.params_infinity if rec.at_infinity else self.params
        if self.rig is None:
            factor = gtsam.SmartProjectionPoseFactorCal3_S2(
                self.noise, self.calibration, self.body_P_sensors[0], params
            )
            for k, _ in slots:
                factor.add(rec.obs[k], X(k))
            return factor
        rig_factor = gtsam.SmartProjectionRigFactorPinholePoseCal3_S2(self.noise, self.rig, params)
        for slot in slots:
            rig_factor.add(rec.xy(slot), X(slot[0]), slot[1])
        return rig_factor

    def _camera_poses(self, T_W_B: dict[int, np.ndarray]) -> dict[Slot, np.ndarray]:
        """Slot -> `T_C_W` (4x4) of that keyframe's camera, for body poses `T_W_B` (keyframe order, then camera)."""
        if not T_W_B:
            return {}
        stack = np.stack(list(T_W_B.values()))  # one batched inverse per camera: the per-pose calls cost more
        per_camera = [np.linalg.inv(stack @ T_B_C) for T_B_C in self.T_B_Cs]
        return {(k, cam): per_camera[cam][i] for i, k in enumerate(T_W_B) for cam in range(len(self.T_B_Cs))}

    def _candidate_slots(self, rec: TrackRecord, T_W_B: dict[int, np.ndarray]) -> tuple[Slot, ...]:
        """The inlier slots of the newest keyframes of `rec` in the window, or () when too few for a factor."""
        cfg = self.config
        ks = sorted(k for k in rec.obs if (k, 0) not in rec.outliers and k in T_W_B)[-cfg.max_track_keyframes :]
        right = [(k, 1) for k in ks if k in rec.obs_right and (k, 1) not in rec.outliers]
        slots = sorted([(k, 0) for k in ks] + right)
        return tuple(slots) if len(ks) >= 2 and len(slots) >= cfg.min_track_keyframes else ()

    @staticmethod
    def _padded(
        rec_slots: list[tuple[TrackRecord, tuple[Slot, ...]]], T_C_W: dict[Slot, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tracks' observations at `slots` as a padded batch: poses `(T, K, 4, 4)`, xy `(T, K, 2)`, mask."""
        lengths = np.array([len(slots) for _, slots in rec_slots])
        n, K = len(rec_slots), int(lengths.max())
        row = {slot: i for i, slot in enumerate(T_C_W)}
        stack = np.concatenate([np.stack(list(T_C_W.values())), np.eye(4)[None]])  # last row pads
        index = np.full((n, K), len(stack) - 1)
        xy = np.zeros((n, K, 2))
        mask = np.arange(K)[None, :] < lengths[:, None]  # row-major: each track's slots in order
        index[mask] = [row[slot] for _, slots in rec_slots for slot in slots]
        xy[mask] = [rec.obs[k] if cam == 0 else rec.obs_right[k] for rec, slots in rec_slots for k, cam in slots]
        return stack[index], xy, mask

    def _fits_infinity(
        self, T_C_W: np.ndarray, xy: np.ndarray, mask: np.ndarray, finite_test: bool = True
    ) -> np.ndarray:
        """Whether each track's masked observations fit one point at infinity (`INFINITY_FIT_RATIO`), for padded
        camera poses `T_C_W (T, K, 4, 4)` and normalised observations `xy (T, K, 2)`. Without `finite_test`, or
        where under `no_parallax_share` of them are within the threshold (the share the caller asks for is then out
        of reach), the threshold alone decides: the finite fit is skipped."""
        R_W_C = np.swapaxes(T_C_W[..., :3, :3], -1, -2)
        inf_err = np.tan(direction_errors(R_W_C, xy, mask))
        fits = inf_err.max(axis=1) <= self.config.outlier_threshold_px / self.focal_px
        if not finite_test or fits.mean() < self.config.no_parallax_share:  # (most do not fit even so)
            return fits
        p_W, ok = triangulate_dlt(T_C_W, xy, mask)
        point_err, _ = reprojection_errors(T_C_W, xy, p_W)
        n = np.maximum(mask.sum(axis=1), 1)

        def rms(err: np.ndarray) -> np.ndarray:
            return np.sqrt(np.where(mask, np.minimum(err, 1.0) ** 2, 0.0).sum(axis=1) / n)

        floor = INFINITY_FIT_FLOOR_PX / self.focal_px
        like_a_point = ok & (rms(inf_err) > INFINITY_FIT_RATIO * np.maximum(rms(point_err), floor))
        return fits & ~like_a_point

    def _usable_slots(
        self, rows: list[tuple[int, TrackRecord, tuple[Slot, ...]]], T_C_W: dict[Slot, np.ndarray], moving: bool
    ) -> tuple[dict[int, tuple[Slot, ...]], set[int]]:
        """Track id -> the slots its factor should use (outliers gated away and recorded), for `rows` of (track id,
        record, candidate slots); unusable: absent. Also the tracks whose factor puts the point at infinity (in a
        window without parallax while `moving`, `no_parallax`, which this sets).

        Per track, the observation with the largest reprojection error of the DLT point is dropped while it exceeds
        the threshold (or the point is behind a camera) and enough observations remain. The drops are recorded as
        outliers (for good) only when what remains is consistent: a young track whose DLT point one gross outlier
        corrupts may lose its good observations first, and then waits for more instead of rejecting them for good
        (`bench/bench_backend_seeds.py --outliers 0.05`). A track at infinity is gated the same way against its
        mean world bearing.
        """
        self.no_parallax = False
        if not rows:  # nothing to judge (no tracks): the trigger holds
            return {}, set()
        looks = False  # like a window without parallax
        cfg = self.config
        poses, xy, keep = self._padded([(rec, slots) for _, rec, slots in rows], T_C_W)
        R_W_C = np.swapaxes(poses[..., :3, :3], -1, -2)
        threshold = cfg.outlier_threshold_px / self.focal_px
        triangulable = parallax_rad(R_W_C, xy, keep) * self.focal_px >= cfg.min_parallax_px
        judged = np.flatnonzero(keep.sum(axis=1) >= NO_PARALLAX_MIN_KEYFRAMES)  # seen long enough to tell
        if (
            cfg.rotation_only_tracks
            and moving
            and len(judged) >= NO_PARALLAX_MIN_TRACKS
            and _turn_deg(T_C_W) >= cfg.no_parallax_min_turn_deg
        ):
            fits = self._fits_infinity(poses[judged], xy[judged], keep[judged], finite_test=not self._no_parallax_on)
            looks = fits.mean() >= cfg.no_parallax_share
        # a trigger with memory: on after NO_PARALLAX_MIN_PLANS plans that look so, off after as many that do not
        step = 1 if looks else -1 if moving else -NO_PARALLAX_MIN_PLANS  # a still body: off at once
        self._no_parallax_plans = min(max(self._no_parallax_plans + step, 0), NO_PARALLAX_MIN_PLANS)
        if self._no_parallax_plans in (0, NO_PARALLAX_MIN_PLANS):
            self._no_parallax_on = self._no_parallax_plans > 0
        self.no_parallax = self._no_parallax_on
        if self.no_parallax:  # noise gives any track a few px of parallax: fitting infinity, it is there
            # every track within the threshold of a point at infinity is one: the strict fit above decides whether
            # the window has parallax, but in a window without, the estimate's own error makes some parallax
            triangulable &= np.tan(direction_errors(R_W_C, xy, keep)).max(axis=1) > threshold

        # each gate: (usable, errors, in front of every camera) of the active tracks
        def dlt_gate(active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            p_W, ok = triangulate_dlt(poses[active], xy[active], keep[active])
            err, z = reprojection_errors(poses[active], xy[active], p_W)
            return ok, err, np.all((z > 0) | ~keep[active], axis=1)

        def direction_gate(active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            # an angle, in the normalised units of the threshold at the image centre
            err = np.tan(direction_errors(R_W_C[active], xy[active], keep[active]))
            ones = np.ones(len(active), bool)
            return ones, err, ones

        usable: dict[int, tuple[Slot, ...]] = {}
        dropped: dict[int, list[Slot]] = {}
        gates = [(np.flatnonzero(triangulable), dlt_gate)]
        if self.no_parallax:  # ids grow with time: the smallest are the longest-lived tracks
            far = np.flatnonzero(~triangulable)
            budget = max(cfg.max_infinity_tracks - len(self.far_landmarks), 0)
            far = far[np.argsort([rows[i][0] for i in far], kind="stable")[:budget]]
            gates.append((np.sort(far), direction_gate))
        for active, gate in gates:
            while len(active):
                ok, err, in_front = gate(active)
                err = np.where(keep[active], err, -1.0)
                worst = np.argmax(err, axis=1)
                good = (err[np.arange(len(active)), worst] <= threshold) & in_front
                for i in active[ok & good]:
                    tid, _, slots = rows[i]
                    usable[tid] = tuple(slot for slot, m in zip(slots, keep[i], strict=False) if m)
                dropping = ok & ~good
                for i, j in zip(active[dropping], worst[dropping], strict=True):
                    keep[i, j] = False
                    dropped.setdefault(i, []).append(rows[i][2][j])
                active = active[dropping]
                active = active[keep[active].sum(axis=1) >= cfg.min_track_keyframes]
        for i, slots in dropped.items():
            tid, rec, _ = rows[i]
            if tid in usable:
                rec.outliers.update(slots)
                self.n_outliers += len(slots)
        at_infinity = {rows[i][0] for i in np.flatnonzero(~triangulable)} & set(usable) if self.no_parallax else set()
        return usable, at_infinity
