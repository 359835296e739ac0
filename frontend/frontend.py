"""The per-frame frontend: KLT tracks -> two-view RANSAC -> (on some frames) classify, verify, detect.

MD-Net cannot run on every frame in real time on 2 cores (bench/bench_frontend.py times a pass), so it runs only
on *classified frames*: frames where new corners are needed (live tracks below `redetect_ratio * max_features`,
at most every `detect_interval_frames` frames unless the tracks are starving) and every `classify_every_n`-th
frame. On a classified frame the new FAST corners get class probabilities and
descriptors from the one network pass; existing tracks are re-classified (probabilities smoothed over time) and
their descriptors verified against the previous check. Between classified frames tracks keep their
probabilities and only KLT + RANSAC run.

With `inference.verdict_latency_frames = d > 0` the pass runs in a thread (`frontend.verdicts_in_flight`) while the
next d frames are tracked: the new corners are tracked from their frame on but stay *pending*, in no frame's
observations, until frame k+d applies the verdict (at their frame-k pixels); a moving corner so never reaches the
backend, and a static one joins d frames later, its observations of frames k .. k+d-1 handed over as that frame's
`backfill` (the backend adds those that fell on keyframes). Re-checks and descriptor checks of that pass apply then
too. A frame with no track to output (the first; after losing every track) waits for its pass as before.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import torch

from mdvio.classes import MOVING
from mdvio.errors import InputError, MdvioError
from mdvio.frontend.classifiers import Classifier, ImageAnalysis, LabelOracle, MDNetClassifier
from mdvio.frontend.config import FrontendConfig, InferenceConfig
from mdvio.frontend.descriptors import DescriptorExtractor, make_descriptor
from mdvio.frontend.fast import config_corners
from mdvio.frontend.mdnet import MDNet
from mdvio.frontend.mdnet_presets import DEFAULT_PRESET, PRESETS
from mdvio.frontend.motion_filter import FilterCounts, apply_motion_filter, predicted_class
from mdvio.frontend.ransac import ransac_essential
from mdvio.frontend.stereo import StereoRig, match_stereo
from mdvio.frontend.tracker import track_klt
from mdvio.frontend.undistort import PointUndistorter
from mdvio.frontend.verdicts_in_flight import PendingClassification, VerdictQueue
from mdvio.frontend.weights import load_mdnet
from mdvio.timing import timed
from mdvio.types import FrameObservations


@dataclass
class FrameStats:
    """What happened to the corners of one frame, and how long each stage took (ms)."""

    t_ns: int
    tracked: int = 0  # tracks carried over that KLT kept
    klt_lost: int = 0  # tracks KLT (or the border) lost
    ransac_inlier_ratio: float | None = None  # None on the first frame or with < 5 tracks
    ransac_outliers: int = 0
    classified: bool = False  # the classifier (MD-Net / oracle) ran on this frame
    detected: int = 0  # new FAST corners before the motion filter
    new_kept: int = 0  # new corners that became tracks
    kept_uv: np.ndarray | None = None  # (new_kept, 2) their pixels, for scoring against labels
    kept_ids: np.ndarray | None = None  # (new_kept,) their track ids
    detected_uv: np.ndarray | None = None  # (detected, 2) every new corner before the filter
    detected_class: np.ndarray | None = None  # (detected,) its predicted class id (-1: tied or no classifier)
    detected_kept: np.ndarray | None = None  # (detected,) whether it became a track
    class_map: np.ndarray | None = None  # the classifier's class map, on classified frames when `keep_class_maps`
    # with verdicts in flight, the frame the detected_* and kept_* pixels (and class_map) belong to: the classified
    # frame, d frames before this one, where its verdict arrived; None: this frame
    classified_t_ns: int | None = None
    # ... and where those corners are on this frame's image (NaN: lost while waiting), for a viewer to draw them
    detected_uv_now: np.ndarray | None = None
    filter: FilterCounts = field(default_factory=FilterCounts)  # new corners and re-checked tracks
    desc_rejected: int = 0  # tracks dropped by descriptor verification
    n_tracks: int = 0  # tracks output for this frame
    stereo_matched: int = 0  # of them, found in the right image (stereo only)
    times_ms: dict[str, float] = field(default_factory=dict)


@dataclass
class _Tracks:
    """Live tracks as parallel arrays."""

    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    uv: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.float32))
    probs: np.ndarray | None = None  # (N, 3), None without a classifier
    desc: np.ndarray | None = None  # (N, D)
    desc_valid: np.ndarray | None = None  # (N,)
    age: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    pending: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))  # (N,) waiting for a class: not output

    def __len__(self) -> int:
        return len(self.ids)

    def select(self, keep: np.ndarray) -> None:
        """Keep only the rows where `keep` is True."""
        for name in ("ids", "uv", "probs", "desc", "desc_valid", "age", "pending"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, value[keep])

    def append(self, other: _Tracks) -> None:
        """Add new tracks after the existing ones."""
        for name in ("ids", "uv", "probs", "desc", "desc_valid", "age", "pending"):
            mine, theirs = getattr(self, name), getattr(other, name)
            if theirs is None:
                continue
            setattr(self, name, theirs if mine is None or len(self) == 0 else np.concatenate([mine, theirs]))


class Frontend:
    """Turns grayscale frames into `FrameObservations` of static tracks.

    Args:
        camera: `fx, fy, undistort_points(uv)` (a `calib.camera.CameraModel`); with a `distort(xy)` method the
            IMU rotation prior also predicts KLT positions.
        config: tunables.
        classifier: MD-Net or the label oracle; None disables classification (and so the motion filter).
        descriptor: extractor for track verification, or None. MD-Net descriptors need an MD-Net analysis:
            from `classifier` when it is MD-Net, else from `descriptor_net`.
        descriptor_net: an MD-Net classifier that only provides descriptors (e.g. with the oracle).
        stereo: the right camera and the rig; `process` then also matches live tracks into the right image.
    """

    def __init__(
        self,
        camera: PointUndistorter,
        config: FrontendConfig | None = None,
        classifier: Classifier | None = None,
        descriptor: DescriptorExtractor | None = None,
        descriptor_net: MDNetClassifier | None = None,
        stereo: StereoRig | None = None,
    ) -> None:
        self.camera = camera
        self.stereo = stereo
        self.config = config or FrontendConfig()
        self.classifier = classifier
        self.descriptor = descriptor
        self.descriptor_net = descriptor_net
        needs_net = descriptor is not None and descriptor.name == "mdnet"
        if needs_net and not isinstance(classifier, MDNetClassifier) and descriptor_net is None:
            raise MdvioError("--descriptor mdnet needs MD-Net: use the mdnet classifier or give descriptor_net")
        self.drop_rule = self.config.filter.drop_rule if classifier is not None and classifier.probabilistic else None
        if self.config.filter.belief_decides:
            self.drop_rule = self.config.filter.unstable_only_rule
        self.tracks = _Tracks()
        self.next_id = 0
        self.frame_index = 0
        self.last_classified = -(10**9)
        self.last_detected = -(10**9)
        self.prev_image: np.ndarray | None = None
        self.focal = 0.5 * (float(camera.fx) + float(camera.fy))
        self.keep_class_maps = False  # FrameStats.class_map for a viewer; off, nothing is computed
        latency = self.config.inference.verdict_latency_frames
        self.verdicts = VerdictQueue(self._analyse_images) if latency > 0 and classifier is not None else None
        # (frame index, ids, normalised xy) of the pending tracks of each recent frame, for the backfill
        self._pending_seen: deque[tuple[int, np.ndarray, np.ndarray]] = deque()
        self._backfill: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (frames back, ids, xy): this frame's

    def close(self) -> None:
        """Stop the classification thread, if any (verdicts not yet due are dropped)."""
        if self.verdicts is not None:
            self.verdicts.close()

    def process(
        self,
        t_ns: int,
        image: np.ndarray,
        R_Ccur_Cprev: np.ndarray | None = None,
        right_image: np.ndarray | None = None,
    ) -> tuple[FrameObservations, FrameStats]:
        """One frame: `(H, W)` uint8 image -> observations of the live tracks and the frame's stats.

        `R_Ccur_Cprev` is the optional rotation from the previous camera frame to this one (from the gyro);
        `right_image`, with a stereo rig, gives the observations' `xy_right`.
        """
        if image is None or image.ndim != 2 or image.dtype != np.uint8:
            raise InputError(f"frame {t_ns}: frontend needs a (H, W) uint8 grayscale image")
        stats = FrameStats(t_ns=int(t_ns))
        times_ms = stats.times_ms
        t_start = time.perf_counter()
        if self.prev_image is not None and len(self.tracks):
            self._track(image, R_Ccur_Cprev, stats, times_ms)
        if self.verdicts is not None:
            for job, (analysis, desc_analysis, pass_ms), wait_ms in self.verdicts.due(self.frame_index):
                times_ms["classify"], times_ms["classify_wait"] = pass_ms, wait_ms
                with timed(times_ms, "verify"):
                    self._apply_verdict(job, analysis, desc_analysis, stats)
        need_detect = self._needs_detection()
        every_n = self.config.classification.classify_every_n
        due = every_n > 0 and self.frame_index - self.last_classified >= every_n
        if need_detect or (due and self.classifier is not None):
            # a frame without any track to output (the first, or after losing them all) waits: nothing to overlap
            if self.verdicts is not None and (~self.tracks.pending).any():
                self._submit_classified_frame(t_ns, image, need_detect, stats, times_ms)
            else:
                self._classified_frame(t_ns, image, need_detect, stats, times_ms)
        shown = ~self.tracks.pending
        with timed(times_ms, "undistort"):
            xy = self._undistort(self.tracks.uv)
        if not shown.all():
            self._pending_seen.append((self.frame_index, self.tracks.ids[~shown], xy[~shown]))
            xy = xy[shown]
        xy_right = None
        if self.stereo is not None and right_image is not None:
            with timed(times_ms, "stereo"):
                cfg = self.config
                xy_right = match_stereo(
                    image,
                    right_image,
                    self.tracks.uv[shown],
                    xy,
                    self.stereo,
                    cfg.stereo.stereo_win_px,
                    cfg.tracking.klt_levels,
                    cfg.stereo.stereo_fb_max_px,
                    cfg.stereo.stereo_max_epipolar_px,
                )
            stats.stereo_matched = int(np.isfinite(xy_right).all(axis=1).sum())
        self.tracks.age += 1
        self.prev_image = image
        self.frame_index += 1
        stats.n_tracks = int(shown.sum())
        stats.times_ms["total"] = 1e3 * (time.perf_counter() - t_start)
        probs = None if self.tracks.probs is None else self.tracks.probs[shown]
        obs = FrameObservations(int(t_ns), self.tracks.ids[shown], xy, probs, xy_right, self._take_backfill())
        return obs, stats

    def _take_backfill(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The earlier observations of the tracks admitted on this frame, as `FrameObservations.backfill`."""
        if not self._backfill:
            return None
        back, ids, xy = (np.concatenate(parts) for parts in zip(*self._backfill, strict=True))
        self._backfill = []
        return back, ids, xy

    @property
    def track_uv(self) -> np.ndarray:
        """`(N, 2)` the output tracks' pixels, in the order of the last `process`'s observations (a copy)."""
        return self.tracks.uv[~self.tracks.pending]

    @property
    def track_ids(self) -> np.ndarray:
        """`(N,)` the output tracks' ids, in the same order (a copy)."""
        return self.tracks.ids[~self.tracks.pending]

    @property
    def track_probs(self) -> np.ndarray | None:
        """`(N, 3)` the output tracks' class probabilities, in the same order (a copy), or None without a classifier."""
        return None if self.tracks.probs is None else self.tracks.probs[~self.tracks.pending]

    def _needs_detection(self) -> bool:
        """Few tracks left, and the last detection is a few frames back (or the tracks are starving).

        In a busy street the motion filter keeps the live count below the re-detect mark for long stretches;
        without the interval every frame would detect and so run MD-Net.
        """
        det, n = self.config.detection, self._budgeted_tracks()
        if n < det.starved_ratio * det.max_features:
            return True
        waited = self.frame_index - self.last_detected >= det.detect_interval_frames
        return n < det.redetect_ratio * det.max_features and waited

    def _budgeted_tracks(self) -> int:
        """The live tracks that count against `max_features`: with `motion_evidence`, those that look static (the
        appearance filter would keep them); the ones that look moving wait for the belief on top, so they never
        take the place of static corners."""
        cfg, probs = self.config, self.tracks.probs
        if not cfg.filter.belief_decides or probs is None or cfg.filter.drop_moving_at is None:
            return len(self.tracks)
        return int((probs[:, MOVING] < cfg.filter.drop_moving_at).sum())

    def _undistort(self, uv: np.ndarray) -> np.ndarray:
        """`(N, 2)` pixels -> `(N, 2)` normalised, also for N = 0."""
        return (
            np.asarray(self.camera.undistort_points(uv.astype(np.float64)), np.float64) if len(uv) else np.zeros((0, 2))
        )

    def _track(
        self, image: np.ndarray, R_Ccur_Cprev: np.ndarray | None, stats: FrameStats, times_ms: dict[str, float]
    ) -> None:
        """KLT from the previous frame, then two-view RANSAC on the undistorted tracks."""
        cfg = self.config
        assert self.prev_image is not None, "_track runs from the second frame on"
        prior = R_Ccur_Cprev if cfg.ransac.use_rotation_prior else None
        with timed(times_ms, "klt"):
            prev_xy = self._undistort(self.tracks.uv)
            predicted = self._predict(prev_xy, prior)
            cur_uv, ok = track_klt(
                self.prev_image,
                image,
                self.tracks.uv,
                predicted,
                cfg.tracking.klt_win_px,
                cfg.tracking.klt_levels,
                cfg.tracking.fb_max_px,
                cfg.detection.border_px / 2,
            )
        stats.klt_lost = int((~ok).sum())
        stats.tracked = int(ok.sum())
        self.tracks.select(ok)
        self.tracks.uv = cur_uv[ok]
        prev_xy = prev_xy[ok]
        with timed(times_ms, "ransac"):
            cur_xy = self._undistort(self.tracks.uv)
            result = ransac_essential(
                prev_xy,
                cur_xy,
                cfg.ransac.ransac_threshold_px / self.focal,
                prior,
                cfg.ransac.ransac_confidence,
                seed=self.frame_index,
            )
        if result.E is not None:
            stats.ransac_inlier_ratio = result.inlier_ratio
            stats.ransac_outliers = int((~result.inliers).sum())
            self.tracks.select(result.inliers)

    def _predict(self, prev_xy: np.ndarray, R_Ccur_Cprev: np.ndarray | None) -> np.ndarray | None:
        """Pixel positions rotated by the gyro prior (infinite-depth assumption), or None."""
        distort = getattr(self.camera, "distort", None)
        if R_Ccur_Cprev is None or distort is None or len(prev_xy) == 0:
            return None
        rays = np.hstack([prev_xy, np.ones((len(prev_xy), 1))]) @ np.asarray(R_Ccur_Cprev, float).T
        ahead = rays[:, 2] > 1e-6
        xy = rays[:, :2] / np.where(ahead, rays[:, 2], 1.0)[:, None]
        predicted = np.asarray(distort(xy), np.float32)
        # points rotating behind the camera: start KLT from where they were
        predicted[~ahead] = self.tracks.uv[~ahead]
        return predicted

    def _analyse(
        self, t_ns: int, image: np.ndarray, times_ms: dict[str, float]
    ) -> tuple[ImageAnalysis | None, ImageAnalysis | None]:
        """The classifier's analysis, and the one that provides MD-Net descriptors (often the same)."""
        analysis = None
        with timed(times_ms, "classify"):
            if self.classifier is not None:
                analysis = self.classifier.analyse(image, t_ns)
        desc_analysis = analysis
        if self._separate_descriptor_net:
            assert self.descriptor_net is not None
            with timed(times_ms, "describe"):
                desc_analysis = self.descriptor_net.analyse(image, t_ns)
        return analysis, desc_analysis

    @property
    def _separate_descriptor_net(self) -> bool:
        """MD-Net descriptors come from a pass of their own (the classifier is not MD-Net)."""
        wants_net = self.descriptor is not None and self.descriptor.name == "mdnet"
        return wants_net and self.descriptor_net is not None and not isinstance(self.classifier, MDNetClassifier)

    def _analyse_images(self, image: np.ndarray, t_ns: int) -> tuple[ImageAnalysis | None, ImageAnalysis | None]:
        """`_analyse` without the stage clock: the verdict thread's pass."""
        return self._analyse(t_ns, image, {})

    def _classified_frame(
        self, t_ns: int, image: np.ndarray, need_detect: bool, stats: FrameStats, times_ms: dict[str, float]
    ) -> None:
        """Classify (re-check tracks, verify descriptors) and, if needed, detect new corners."""
        analysis, desc_analysis = self._analyse(t_ns, image, times_ms)
        stats.classified = analysis is not None
        if analysis is not None and self.keep_class_maps:
            stats.class_map = analysis.class_map()
        self.last_classified = self.frame_index
        if len(self.tracks):
            with timed(times_ms, "verify"):
                self._recheck_tracks(image, analysis, desc_analysis, stats)
        if need_detect:
            self.last_detected = self.frame_index
            with timed(times_ms, "detect"):
                self._detect(image, analysis, desc_analysis, stats)

    def _submit_classified_frame(
        self, t_ns: int, image: np.ndarray, need_detect: bool, stats: FrameStats, times_ms: dict[str, float]
    ) -> None:
        """`_classified_frame` with the verdict in flight: the pass starts in the verdict thread, the new corners
        become pending tracks, and frame `frame_index + d` applies the rest (`_apply_verdict`)."""
        assert self.verdicts is not None
        stats.classified = True
        self.last_classified = self.frame_index
        checked = ~self.tracks.pending
        new_uv = np.zeros((0, 2), np.float32)
        if need_detect:
            self.last_detected = self.frame_index
            with timed(times_ms, "detect"):
                new_uv = self._new_corners(image)
        new_ids = np.arange(self.next_id, self.next_id + len(new_uv), dtype=np.int64)
        self.next_id += len(new_uv)
        latency = self.config.inference.verdict_latency_frames
        self.verdicts.submit(
            self.frame_index + latency,
            t_ns,
            image,
            (self.tracks.ids[checked], self.tracks.uv[checked]),
            (new_ids, new_uv),
        )
        n = len(new_uv)
        pending = _Tracks(new_ids, new_uv.copy(), age=np.zeros(n, np.int64), pending=np.ones(n, bool))
        pending.probs = np.full((n, 3), np.nan)  # a class arrives with the verdict
        if self.descriptor is not None:
            size = 0 if self.tracks.desc is None else self.tracks.desc.shape[1]
            dtype = np.float32 if self.tracks.desc is None else self.tracks.desc.dtype
            pending.desc, pending.desc_valid = np.zeros((n, size), dtype), np.zeros(n, bool)
        self.tracks.append(pending)

    def _apply_verdict(
        self,
        job: PendingClassification,
        analysis: ImageAnalysis | None,
        desc_analysis: ImageAnalysis | None,
        stats: FrameStats,
    ) -> None:
        """The verdict of a pass in flight: re-check the tracks it saw that still live, then admit or drop its
        pending corners, each at its pixels in the classified frame."""
        stats.classified_t_ns = job.t_ns
        if analysis is not None and self.keep_class_maps:
            stats.class_map = analysis.class_map()
        # track ids grow along the rows (new tracks are appended), so rows found by id come in the job's order
        alive = np.isin(job.checked_ids, self.tracks.ids)
        rows = np.flatnonzero(np.isin(self.tracks.ids, job.checked_ids[alive]))
        if len(rows):
            self._recheck_tracks(job.image, analysis, desc_analysis, stats, rows, job.checked_uv[alive])
        uv = job.new_uv
        probs, keep = self._judge_new(uv, analysis, stats)
        live = np.isin(job.new_ids, self.tracks.ids)
        admitted = keep & live
        stats.detected_kept = admitted
        rows = np.flatnonzero(np.isin(self.tracks.ids, job.new_ids[admitted]))
        if probs is not None and self.tracks.probs is not None:
            self.tracks.probs[rows] = probs[admitted]
        if self.descriptor is not None and len(rows):
            assert self.tracks.desc is not None and self.tracks.desc_valid is not None
            desc, valid = self.descriptor.compute(job.image, uv[admitted], desc_analysis)
            if self.tracks.desc.shape[1] != desc.shape[1]:  # the run's first descriptors: no row holds one yet
                self.tracks.desc = np.zeros((len(self.tracks), desc.shape[1]), desc.dtype)
            self.tracks.desc[rows], self.tracks.desc_valid[rows] = desc, valid
        self.tracks.pending[rows] = False
        stats.detected_uv_now = np.full((len(uv), 2), np.nan, np.float32)
        stats.detected_uv_now[live] = self.tracks.uv[np.isin(self.tracks.ids, job.new_ids)]
        self.tracks.select(~np.isin(self.tracks.ids, job.new_ids[~admitted]))
        for k, ids, xy in self._pending_seen:  # what they saw while waiting goes to the backend now
            seen = np.isin(ids, job.new_ids[admitted])
            if seen.any():
                self._backfill.append((np.full(int(seen.sum()), self.frame_index - k, np.int64), ids[seen], xy[seen]))
        classified = self.frame_index - self.config.inference.verdict_latency_frames
        while self._pending_seen and self._pending_seen[0][0] <= classified:  # later jobs' corners came later
            self._pending_seen.popleft()
        stats.new_kept = int(admitted.sum())
        stats.kept_ids, stats.kept_uv = job.new_ids[admitted], uv[admitted]

    def _recheck_tracks(
        self,
        image: np.ndarray,
        analysis: ImageAnalysis | None,
        desc_analysis: ImageAnalysis | None,
        stats: FrameStats,
        rows: np.ndarray | None = None,
        uv: np.ndarray | None = None,
    ) -> None:
        """Smooth the class probabilities of live tracks, re-apply the filter, verify descriptors: of every track,
        or of the tracks at indices `rows`, looked at pixels `uv` of `image` (a verdict in flight: where they were
        in the classified frame)."""
        cfg = self.config
        rows = np.arange(len(self.tracks)) if rows is None else rows
        uv = self.tracks.uv[rows] if uv is None else uv
        drop = np.zeros(len(self.tracks), bool)
        if analysis is not None and self.tracks.probs is not None:
            a = cfg.classification.prob_smoothing
            probs = (1 - a) * self.tracks.probs[rows] + a * analysis.class_probs_at(uv)
            self.tracks.probs[rows] = probs
            keep, counts = apply_motion_filter(probs, cfg.filter.motion_filter, self.drop_rule)
            stats.filter.add(counts)
            drop[rows[~keep]] = True
            rows, uv = rows[keep], uv[keep]
        if self.descriptor is not None and len(rows):
            # every track got a descriptor row when it was detected (_detect) while a descriptor is set
            assert self.tracks.desc is not None and self.tracks.desc_valid is not None
            desc, valid = self.descriptor.compute(image, uv, desc_analysis)
            old, old_valid = self.tracks.desc[rows], self.tracks.desc_valid[rows]
            both = valid & old_valid
            verify = cfg.verification
            bound = (
                self.descriptor.max_distance
                if verify.descriptor_max_distance is None
                else verify.descriptor_max_distance
            )
            bad = both & (self.descriptor.distance(desc, old) > bound)
            stats.desc_rejected += int(bad.sum())
            # the first valid descriptor stays the reference unless told to follow the track
            keep_old = old_valid if verify.verify_reference == "first" else ~valid
            self.tracks.desc[rows] = np.where(keep_old[:, None], old, desc)
            self.tracks.desc_valid[rows] = valid | old_valid
            drop[rows[bad]] = True
        self.tracks.select(~drop)

    def _new_corners(self, image: np.ndarray) -> np.ndarray:
        """`(N, 2)` FAST corners away from live tracks, as many as `max_features` leaves room for."""
        cfg = self.config
        mask = np.full(image.shape, 255, np.uint8)
        for u, v in np.rint(self.tracks.uv).astype(int):
            cv2.circle(mask, (int(u), int(v)), cfg.detection.min_distance_px, 0, -1)
        room = cfg.detection.max_features - self._budgeted_tracks()
        return config_corners(image, cfg, room, mask)

    def _detect(
        self, image: np.ndarray, analysis: ImageAnalysis | None, desc_analysis: ImageAnalysis | None, stats: FrameStats
    ) -> None:
        """FAST corners away from live tracks, filtered by class, become new tracks."""
        uv = self._new_corners(image)
        new = _Tracks(uv=uv, age=np.zeros(len(uv), np.int64), pending=np.zeros(len(uv), bool))
        probs, keep = self._judge_new(uv, analysis, stats)
        if probs is not None:
            new.uv, new.probs, new.age, new.pending = uv[keep], probs[keep], new.age[keep], new.pending[keep]
        if self.descriptor is not None:
            new.desc, new.desc_valid = self.descriptor.compute(image, new.uv, desc_analysis)
        new.ids = np.arange(self.next_id, self.next_id + len(new.uv), dtype=np.int64)
        self.next_id += len(new.uv)
        stats.new_kept = len(new.uv)
        stats.kept_uv = new.uv
        stats.kept_ids = new.ids
        self.tracks.append(new)

    def _judge_new(
        self, uv: np.ndarray, analysis: ImageAnalysis | None, stats: FrameStats
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """New corners `uv (N, 2)` -> their class probabilities (None without a classifier) and the motion filter's
        keep mask (all True without one); counts them into `stats` (detected_*, filter)."""
        stats.detected, stats.detected_uv = len(uv), uv
        stats.detected_class, stats.detected_kept = np.full(len(uv), -1, np.int64), np.ones(len(uv), bool)
        if analysis is None:
            return None, stats.detected_kept
        probs = analysis.class_probs_at(uv)
        keep, counts = apply_motion_filter(probs, self.config.filter.motion_filter, self.drop_rule)
        stats.filter.add(counts)
        stats.detected_class, stats.detected_kept = predicted_class(probs), keep
        return probs, keep


def make_classifier(
    name: str,
    weights: str | Path | None = None,
    preset: str = DEFAULT_PRESET,
    labels_dir: str | Path | None = None,
    torch_threads: int = InferenceConfig().torch_threads,
    random_init_seed: int | None = None,
    input_scale: float | None = None,
    runtime: str = "torch",
) -> Classifier | None:
    """`mdnet` (weights file, packaged default, or seeded random init), `oracle` (label folder), `motion-oracle`
    (label folder, moving_now/ beside it) or `none`.

    `input_scale` overrides the scale MD-Net's weights were made to see images at (fully convolutional, it runs
    at any: `cpu-fine`, trained at 0.5, matches HPatches better at 0.75; bench/train_input_scale.py scores it).
    `runtime`: MD-Net's pass by torch or onnxruntime (`frontend.config.InferenceConfig`)."""
    if name == "none":
        return None
    if name == "oracle":
        if labels_dir is None:
            raise MdvioError("the label oracle needs a labels folder (mav0/cam0/labels)")
        return LabelOracle(labels_dir)
    if name == "motion-oracle":  # moving_now/ beside the labels folder: the truth of motion, not of class
        from mdvio.frontend.classifiers import MotionOracle

        if labels_dir is None:
            raise MdvioError("the motion oracle needs a labels folder (mav0/cam0/labels, moving_now/ beside it)")
        return MotionOracle(labels_dir)
    if name == "mdnet":
        if random_init_seed is not None:
            torch.manual_seed(random_init_seed)
            net = MDNet(PRESETS[preset]).eval()
        else:
            net = load_mdnet(weights, preset)
        if input_scale is not None:
            if not 0.1 <= input_scale <= 2.0:
                raise InputError(f"MD-Net input scale {input_scale}: expected a value in [0.1, 2]")
            net.config = replace(net.config, input_scale=float(input_scale))
        return MDNetClassifier(net, torch_threads, runtime)
    raise MdvioError(f"unknown classifier {name!r}; choose mdnet, oracle, motion-oracle or none")


def build_frontend(
    camera: PointUndistorter,
    config: FrontendConfig | None = None,
    labels_dir: str | Path | None = None,
    random_init_seed: int | None = None,
) -> Frontend:
    """The frontend `config` describes: its classifier (`classification`: name, weights, preset, input scale) and
    its descriptor (`verification.descriptor`) made from their names, as the CLI spells them.

    `labels_dir` is the label oracles' folder; `random_init_seed` gives MD-Net seeded random weights instead of
    trained ones (tests, timing)."""
    config = config or FrontendConfig()
    threads, runtime = config.inference.torch_threads, config.inference.runtime
    c = config.classification
    clf = make_classifier(
        c.classifier, c.weights, c.preset, labels_dir, threads, random_init_seed, c.input_scale, runtime
    )
    descriptor = make_descriptor(config.verification.descriptor)
    descriptor_net: MDNetClassifier | None = None
    if descriptor is not None and descriptor.name == "mdnet" and not isinstance(clf, MDNetClassifier):
        net_clf = make_classifier("mdnet", c.weights, c.preset, None, threads, random_init_seed, c.input_scale, runtime)
        assert isinstance(net_clf, MDNetClassifier)
        descriptor_net = net_clf
    return Frontend(camera, config, clf, descriptor, descriptor_net)


def summarize(stats: list[FrameStats]) -> dict:
    """Run totals for `report.json`: corners, drops per class, mean RANSAC inlier ratio, stage times (ms)."""
    total = FilterCounts()
    for s in stats:
        total.add(s.filter)
    ratios = [s.ransac_inlier_ratio for s in stats if s.ransac_inlier_ratio is not None]
    stages = sorted({k for s in stats for k in s.times_ms})
    times = {}
    for k in stages:
        values = np.array([s.times_ms.get(k, 0.0) for s in stats])
        times[k] = {
            "mean": float(values.mean()),
            "median": float(np.median(values)),
            "p95": float(np.percentile(values, 95)),
        }
    return {
        "frames": len(stats),
        "classified_frames": int(sum(s.classified for s in stats)),
        "corners_detected": int(sum(s.detected for s in stats)),
        "corners_kept": int(sum(s.new_kept for s in stats)),
        "filter_checked": total.seen,
        "filter_dropped": dict(total.dropped),
        "klt_lost": int(sum(s.klt_lost for s in stats)),
        "ransac_outliers": int(sum(s.ransac_outliers for s in stats)),
        "desc_rejected": int(sum(s.desc_rejected for s in stats)),
        "ransac_inlier_ratio_mean": float(np.mean(ratios)) if ratios else None,
        "tracks_per_frame_mean": float(np.mean([s.n_tracks for s in stats])) if stats else 0.0,
        "stereo_matched_per_frame_mean": float(np.mean([s.stereo_matched for s in stats])) if stats else 0.0,
        "times_ms": times,
    }
