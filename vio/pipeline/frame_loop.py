"""`vio run` on an image sequence: EuRoC reader -> frontend (MD-Net, FAST, KLT, RANSAC) -> GTSAM backend -> files.

Data flows one way; images are decoded ahead (`vio.pipeline.prefetch`) and the backend runs in a child process a few
frames behind the frontend (`vio.pipeline.backend_worker`). Poses are written as they come (`trajectory.txt`, TUM,
`T_W_B` per camera frame after initialization; `trajectory_smoothed.txt`, each keyframe once it leaves the sliding
window) and `report.json` is refreshed every few seconds and on any stop (see `vio.report.output`).
"""

from __future__ import annotations

import logging
import time
from collections import Counter, deque
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mdvio.backend.imu_gaps import imu_gap_between
from mdvio.backend.online_calibration import OnlineCalibration
from mdvio.backend.report import BackendReport
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.sequence import Sequence
from mdvio.errors import InputError, MdvioError
from mdvio.frontend.frontend import FrameStats, Frontend, build_frontend, summarize
from mdvio.frontend.motion_filter import predicted_class
from mdvio.frontend.stereo import StereoRig
from mdvio.frontend.track_lengths import TrackLengths
from mdvio.stream_limits import IMU_SPLIT_GAP_S
from mdvio.types import Frame, FrameObservations
from mdvio.vio.config import PipelineConfig
from mdvio.vio.pipeline.backend_worker import REPLY_TIMEOUT_S, BackendResult, BackendWorker
from mdvio.vio.pipeline.gyro_prior import body_rotation, camera_rotation
from mdvio.vio.pipeline.prefetch import Prefetcher, load_pair
from mdvio.vio.report.filter_watch import FilterWatch
from mdvio.vio.report.health import run_health
from mdvio.vio.report.kept_true_class import KeptTrueClass
from mdvio.vio.report.output import RunOutput
from mdvio.vio.report.run_report import FrontendReport, RunReport
from mdvio.vio.report.stage_times import StageTimes
from mdvio.vio.report.verdict import run_verdict
from mdvio.vio.viewer.events import BackendView, CameraSetup, EventView, FrameView
from mdvio.vio.viewer.run_view import RunView

log = logging.getLogger(__name__)

# frontend stage names -> the names the report uses (the budget: decode, MD-Net, FAST, tracking, RANSAC)
_STAGE_NAMES = {
    "classify": "mdnet",
    "classify_wait": "mdnet_wait",  # with verdicts in flight: how long the frame waited for a pass
    "describe": "mdnet_descriptors",
    "detect": "fast",
    "klt": "tracking",
    "ransac": "ransac",
    "verify": "verify",
    "undistort": "undistort",
    "total": "frontend_total",
}
# Called with each frame's camera stamp, its tracks' ids and pixels, and the ids the estimator used, in frame order.
UsedTracksObserver = Callable[[int, np.ndarray, np.ndarray, np.ndarray], None]
_REPORT_EVERY_S = 2.0
_INTERRUPTED_WAIT_S = 15.0  # after Ctrl-C, how long a silent backend may keep the run from ending, s


def _make_frontend(seq: Sequence, config: PipelineConfig) -> Frontend:
    # a folder without labels gets the oracle's own "not found" error; a bag has no label images at all
    oracle = config.frontend.classification.classifier in ("oracle", "motion-oracle")
    frontend = build_frontend(seq.cam0.camera, config.frontend, seq.labels_path if oracle else None)
    if config.run.stereo:
        assert seq.cam1 is not None  # _frame_pairs refuses stereo without a cam1
        frontend.stereo = StereoRig(seq.cam1.camera, np.linalg.inv(seq.cam1.T_B_C) @ seq.cam0.T_B_C)
    return frontend


def _online_calibration(seq: Sequence, config: PipelineConfig) -> OnlineCalibration | None:
    """The online calibration the config asks for, or None."""
    cfg = config.backend.calibration
    if not (cfg.time_offset or cfg.extrinsic_rotation):
        return None
    if cfg.extrinsic_rotation and config.run.stereo:
        # the correction rotates the left camera's bearings; the rig's right camera would need its own
        raise InputError("backend.calibration.extrinsic_rotation: online extrinsics are mono only (drop --stereo)")
    return OnlineCalibration(
        cfg,
        seq.imu,
        seq.cam0.T_B_C[:3, :3],
        float(seq.cam0.camera.fx),
        seq.imu_sensor.noise.gyro_noise_density,
        seq.cam0.timeshift_cam_imu_s,
    )


def _frame_pairs(seq: Sequence, config: PipelineConfig) -> list[tuple[Frame, Frame | None]]:
    """`(cam0 frame, cam1 frame of the same stamp, or None in mono)` pairs."""
    left = seq.frames(0)[: config.run.max_frames]
    if not config.run.stereo:
        return [(f, None) for f in left]
    if seq.cam1 is None:
        raise InputError(f"{seq.where}: --stereo needs a second camera (mav0/cam1), and there is none")
    right = {f.t_ns: f for f in seq.frames(1)}
    return [(f, right.get(f.t_ns)) for f in left]


def _checked_pairs(seq: Sequence, config: PipelineConfig) -> list[tuple[Frame, Frame | None]]:
    """The frame pairs to run, from a sequence whose provider checked its streams (`datasets.sequence`);
    InputError, before any output exists, when there is nothing to run."""
    if seq.streams is None:
        raise InputError(f"{seq.where}: its streams were never checked (open it with datasets.open_sequence)")
    return _frame_pairs(seq, config)


class _Loop:
    """The per-frame state of one run: frontend, backend, timers and counters."""

    def __init__(
        self,
        seq: Sequence,
        config: PipelineConfig,
        out: RunOutput,
        duration_s: float,
        observer: UsedTracksObserver | None = None,
        view: RunView | None = None,
    ) -> None:
        self.seq, self.config, self.out, self.duration_s = seq, config, out, duration_s
        self.observer = observer
        self.view = view
        self.T_B_C = seq.cam0.T_B_C
        self.shift_ns = round(seq.cam0.timeshift_cam_imu_s * 1e9)
        self.backend = BackendWorker(  # before the frontend loads MD-Net: the child is forked from a lean process
            self.T_B_C,
            float(seq.cam0.camera.fx),
            seq.imu_sensor.noise,
            config.backend,
            seq.imu,
            separate_process=config.run.backend_process,
            T_B_C1=seq.cam1.T_B_C if config.run.stereo and seq.cam1 is not None else None,
            motion_evidence=config.frontend.filter.belief_decides,
            window_points=view is not None,
        )
        self.frontend = _make_frontend(seq, config)
        self.frontend.keep_class_maps = view is not None
        self.view_frames: deque[tuple[int, int]] = deque()  # (frame index, camera t_ns) awaiting the backend
        self.failures_shown = 0
        self.first_t_ns = 0  # the first frame's stamp (IMU clock): the backend's failure times count from it
        if view is not None:
            camera = seq.cam0.camera
            view.put(CameraSetup(camera.K, camera.width, camera.height, self.T_B_C))
        self.calibration = _online_calibration(seq, config)
        self.held: list[tuple[int, FrameObservations]] = []  # (camera t_ns, observations) until the first estimate
        self.last_submitted_ns = np.iinfo(np.int64).min
        self.times = StageTimes()
        self.frame_stats: list[FrameStats] = []
        self.track_lengths = TrackLengths()
        self.filter_watch = FilterWatch()
        self.kept_true_class = KeptTrueClass(seq.labels_dir) if seq.labels_dir is not None else None
        self.submitted_pixels: deque[tuple[int, np.ndarray, np.ndarray]] = deque()  # (camera t_ns, ids, uv)
        self.used_per_frame: list[int] = []  # tracks the estimator used, per frame it estimated
        self.counts: Counter = Counter()
        self.prev_t_ns: int | None = None
        self.bias_gyro = np.zeros(3)
        self.bias_by_frame: deque[tuple[int, np.ndarray]] = deque()  # (submitted frame index, gyro bias after it)
        self.n_submitted = self.n_collected = 0
        self.last_save = time.perf_counter()
        self.wait_s = REPLY_TIMEOUT_S  # for each answer of the backend

    def step(self, frame, image: np.ndarray | None, decode_ms: float, right: np.ndarray | None = None) -> None:
        """Track one decoded frame (and its right image, stereo), hand it to the backend, write the poses of the
        frames the backend finished."""
        self.times.add("decode", decode_ms)
        if image is None:
            self.counts["undecodable_image"] += 1
            log.warning("frame %d: image %s does not decode; skipped", frame.t_ns, frame.path)
            return
        camera = self.seq.cam0.camera
        if image.shape != (camera.height, camera.width) or (right is not None and right.shape != image.shape):
            # KLT and the calibration need every frame at the calibrated size; one odd frame is skipped, not fatal,
            # but a sequence that starts at another size does not match its calibration at all
            if self.counts["frames_processed"] == 0:
                raise InputError(
                    f"{frame.path}: image is {image.shape[1]}x{image.shape[0]}, the calibration (sensor.yaml) says "
                    f"{camera.width}x{camera.height}"
                )
            self.counts["wrong_size_image"] += 1
            log.warning(
                "frame %d: image %s is %dx%d, the calibration says %dx%d; skipped",
                frame.t_ns, frame.path, image.shape[1], image.shape[0], camera.width, camera.height,
            )  # fmt: skip
            return
        t_ns = frame.t_ns + self.shift_ns
        T_B_C = self.T_B_C
        if self.calibration is not None:  # its estimate, the calibration's until the first solve
            t_ns = frame.t_ns + round(self.calibration.time_offset_s() * 1e9)
            if self.prev_t_ns is not None:  # the gyro prior's interval is never negative
                t_ns = max(t_ns, self.prev_t_ns + 1)
            T_B_C = self.calibration.T_B_C(self.T_B_C)
        prior = None
        if self.prev_t_ns is not None and not self._imu_gap_since_previous(t_ns):
            R_B0_B1 = body_rotation(self.seq.imu, self.prev_t_ns, t_ns, self._bias_for_frontend())
            prior = camera_rotation(R_B0_B1, T_B_C)
        self.times.current = "frontend"
        # the frontend keys per-image data (label files) by the camera's stamp; the backend works on the IMU clock
        obs, stats = self.frontend.process(frame.t_ns, image, prior, right)
        obs.t_ns = t_ns
        if self.calibration is not None:
            started = time.perf_counter()
            self.calibration.add_frame(frame.t_ns * 1e-9, obs.track_ids, obs.xy)
            self.times.add("calibration", (time.perf_counter() - started) * 1e3)
        for name, ms in stats.times_ms.items():
            self.times.add(_STAGE_NAMES.get(name, name), ms)
        self.frame_stats.append(stats)
        self.track_lengths.add(obs.track_ids)
        if self.kept_true_class is not None:  # the new corners' pixels are the classified frame's
            t_classified = frame.t_ns if stats.classified_t_ns is None else stats.classified_t_ns
            self.kept_true_class.add(t_classified, stats.kept_uv)
            self.kept_true_class.add_detected(t_classified, stats.detected_uv, stats.kept_ids, stats.kept_uv)
        if self.kept_true_class is not None or self.observer is not None:
            self.submitted_pixels.append((frame.t_ns, obs.track_ids, self.frontend.track_uv))
        warning = self.filter_watch.check(stats.filter)
        if warning:
            log.warning(warning)
        if self.view is not None:
            self._show_frame(frame.t_ns, image, stats, t_ns)
        self.times.current = "backend"
        self._submit(frame.t_ns, obs)
        while self.backend.n_pending > self.config.run.backend_lag_frames:
            self._write(self.backend.collect(self.wait_s))
        if time.perf_counter() - self.last_save > _REPORT_EVERY_S:
            self.drain()  # the report needs an idle backend
            self.measure(self.out.report, self.duration_s)
            self.out.save()
            self.last_save = time.perf_counter()
        self.prev_t_ns = t_ns
        self.counts["frames_processed"] += 1

    def _submit(self, t_cam_ns: int, obs: FrameObservations) -> None:
        """Hand a frame to the backend; with the online calibration on, stamped and corrected by its estimate.

        Until the first estimates (offset, rotation) the frames are held, not submitted: a start (initialisation)
        from frames stamped with a wrong offset, or seen through a wrong extrinsic, leaves an error the rest of the
        run keeps. The hold ends with those estimates, or after `backend.calibration.hold_s` (a camera too still
        to say: its start is a static one)."""
        if self.calibration is None:
            self.backend.submit(obs)
            self.n_submitted += 1
            return
        self.held.append((t_cam_ns, obs))
        if self.calibration.holding(t_cam_ns * 1e-9):
            return
        offset_ns = round(self.calibration.time_offset_s() * 1e9)
        for cam_ns, held in self.held:
            held.t_ns = max(cam_ns + offset_ns, self.last_submitted_ns + 1)  # a new estimate never reorders frames
            held.xy = self.calibration.corrected_bearings(held.xy)
            if held.backfill is not None:  # verdicts in flight: the earlier bearings of newly admitted tracks too
                back, ids, xy = held.backfill
                held.backfill = (back, ids, self.calibration.corrected_bearings(xy))
            self.backend.submit(held)
            self.n_submitted += 1
            self.last_submitted_ns = held.t_ns
        self.held.clear()

    def _show_frame(self, t_cam_ns: int, image: np.ndarray, stats: FrameStats, t_ns: int) -> None:
        """Hand the frame to the view: its image, new corners, tracks, drops, stage times, the IMU since the last."""
        assert self.view is not None
        index = self.counts["frames_processed"]
        none = np.zeros((0, 2), np.float32)
        imu = self.seq.imu.between(self.prev_t_ns if self.prev_t_ns is not None else t_ns, t_ns)
        if index == 0:
            self.first_t_ns = t_ns
        uv = stats.detected_uv if stats.detected_uv is not None else none
        cls = stats.detected_class if stats.detected_class is not None else np.zeros(0, np.int64)
        kept = stats.detected_kept if stats.detected_kept is not None else np.zeros(0, bool)
        if stats.detected_uv_now is not None:  # a verdict in flight: its corners where they are now, if still there
            shown = np.isfinite(stats.detected_uv_now).all(axis=1)
            uv, cls, kept = stats.detected_uv_now[shown], cls[shown], kept[shown]
        self.view.put(
            FrameView(
                index,
                t_cam_ns,
                image,
                uv,
                cls,
                kept,
                self.frontend.track_ids,
                self.frontend.track_uv,
                stats.n_tracks,
                dict(stats.filter.dropped),
                {_STAGE_NAMES.get(k, k): v for k, v in stats.times_ms.items()},
                stats.class_map,
                None if (probs := self.frontend.track_probs) is None else predicted_class(probs),
                imu.t_ns,
                imu.gyro,
                imu.accel,
            )
        )
        self.view_frames.append((index, t_cam_ns))

    def _imu_gap_since_previous(self, t_ns: int) -> bool:
        """Whether the IMU has a hole since the previous frame: its rotation is then no prior for the tracker."""
        assert self.prev_t_ns is not None
        return imu_gap_between(self.seq.imu, self.prev_t_ns, t_ns, round(IMU_SPLIT_GAP_S * 1e9)) is not None

    def drain(self) -> None:
        """Wait for every frame the backend still has and write their poses."""
        while self.backend.n_pending:
            self._write(self.backend.collect(self.wait_s))

    def finish(self, interrupted: bool) -> None:
        """Write the poses of the frames still in the backend, then the window's smoothed keyframes.

        After an interrupt the backend gets a short wait, and a silent one costs its pending frames' poses, not
        the interrupt: Ctrl-C must end a run.
        """
        if interrupted:
            self.wait_s = _INTERRUPTED_WAIT_S
        if self.held and self.calibration is not None:  # a sequence shorter than the hold
            self.calibration.stop_holding()
            self._submit(*self.held.pop())
        try:
            self.drain()
            last = self.backend.finish(self.wait_s)
            self.out.write_smoothed(last)
            if self.view is not None and last:  # the window's keyframes, final at the end
                index = self.counts["frames_processed"] - 1
                self.view.put(BackendView(index, last[-1].t_ns, [], last, None))
        except MdvioError as err:
            if not interrupted:
                raise
            log.warning("after the interrupt: %s; the frames it still had get no pose", err)

    def _bias_for_frontend(self) -> np.ndarray:
        """The gyro bias after the newest frame at least `backend_lag_frames` back: always done by now, so what
        the frontend sees never depends on how far the backend process happens to be."""
        newest_allowed = self.n_submitted - 1 - self.config.run.backend_lag_frames
        while self.bias_by_frame and self.bias_by_frame[0][0] <= newest_allowed:
            self.bias_gyro = self.bias_by_frame.popleft()[1]
        return self.bias_gyro

    def _write(self, result: BackendResult) -> None:
        states, ms, smoothed, used_ids, points_W = result
        if self.view is not None and self.view_frames:
            index, t_cam_ns = self.view_frames.popleft()
            self.view.put(BackendView(index, t_cam_ns, states, smoothed, ms, points_W))
        if states:
            self.used_per_frame.append(len(used_ids))
        if self.submitted_pixels:
            t_cam_ns, ids, uv = self.submitted_pixels.popleft()
            if self.kept_true_class is not None:
                self.kept_true_class.add_used(t_cam_ns, used_ids, uv[np.isin(ids, used_ids)])
            if self.observer is not None:
                self.observer(t_cam_ns, ids, uv, used_ids)
        self.n_collected += 1
        self.times.add("backend", ms)
        for state in states:
            self.out.write(state)
        self.out.write_smoothed(smoothed)
        if states:
            self.bias_by_frame.append((self.n_collected - 1, states[-1].bias_gyro))

    def measure(self, report: RunReport, duration_s: float) -> None:
        """Set the report's measured part (stages, corners, backend, real-time factor) as it stands now."""
        wall = self.out.elapsed_s()
        frontend = summarize(self.frame_stats) if self.frame_stats else {}
        frontend.pop("times_ms", None)
        used = self.used_per_frame
        backend = self.backend.report(self.wait_s)
        report.frames_processed = self.counts["frames_processed"]
        report.undecodable_images = self.counts["undecodable_image"]
        report.wrong_size_images = self.counts["wrong_size_image"]
        report.realtime_factor = round(duration_s / wall, 3) if wall > 0 else None
        report.stages_ms = self.times.summary()
        report.cpu_s = {"pipeline": round(self.out.cpu_s(), 3)}
        if isinstance(backend, BackendReport) and backend.process_cpu_s is not None:
            report.cpu_s["backend"] = backend.process_cpu_s
        report.frontend = (
            FrontendReport(
                **frontend,
                filter_dropped_share=round(self.filter_watch.dropped_share, 4),
                track_length_frames=self.track_lengths.summary(),
                tracks_used_per_frame_mean=round(float(np.mean(used)), 1) if used else 0.0,
                kept_true_class=None if self.kept_true_class is None else self.kept_true_class.summary(),
            )
            if frontend
            else None
        )
        report.backend = backend
        if self.view is not None and isinstance(backend, BackendReport):
            self._show_failures(backend)
        report.health = run_health(self.seq, self.counts, backend)
        if self.calibration is not None:
            report.calibration = self.calibration.report(self.T_B_C)

    def _show_failures(self, backend: BackendReport) -> None:
        """The failures (resets, splits) the view has not shown yet, as events at their time."""
        assert self.view is not None
        for failure in backend.failures[self.failures_shown :]:  # their time counts from the first frame's
            text = f"{failure.detail} -> {failure.action}"
            self.view.put(EventView(self.first_t_ns + round(failure.t_s * 1e9), failure.kind, text))
        self.failures_shown = len(backend.failures)


def _warn_if_calibration_wrong(report: RunReport, out_dir: str | Path) -> None:
    """One line when the online estimate contradicts the calibration file (`calibration.beyond_prior`)."""
    cal = report.calibration
    if cal is None or not cal.beyond_prior:
        return
    moved = []
    if "time_offset" in cal.beyond_prior:
        moved.append(
            f"time offset {cal.time_offset_s * 1e3:+.1f} ms (the file says {cal.prior_time_offset_s * 1e3:+.1f})"
        )
    if "extrinsic_rotation" in cal.beyond_prior:
        moved.append("extrinsic rotation by " + ", ".join(f"{d:+.2f}" for d in cal.rotation_correction_deg) + " deg")
    log.warning(
        "the calibration is wrong: the run estimated %s; "
        "`vio calib --estimate %s` writes the estimate into a calibration file",
        " and ".join(moved), Path(out_dir) / "report.json",
    )  # fmt: skip


def _sequence_duration_s(frames: list) -> float:
    return (frames[-1].t_ns - frames[0].t_ns) * 1e-9 if len(frames) > 1 else 0.0


def run_sequence(
    sequence: str | Path,
    out_dir: str | Path,
    config: PipelineConfig | None = None,
    seq: Sequence | None = None,
    observer: UsedTracksObserver | None = None,
    view: RunView | None = None,
) -> RunReport:
    """Run the whole pipeline on an EuRoC/ASL folder; returns the report also saved as `out_dir/report.json`.
    `seq`: the folder or bag already opened by the caller (it is then not read again); `observer`: told which
    tracks the estimator used on every frame (`vio classify --belief` draws them); `view`: given every frame
    and every backend result as they happen (`--view`, `--rrd`, `--mcap`; the caller closes it)."""
    config = config or PipelineConfig()
    seq = seq or open_euroc(sequence)
    pairs = _checked_pairs(seq, config)
    frames = [left for left, _ in pairs]
    duration = _sequence_duration_s(frames)
    base = RunReport(
        sequence=str(sequence),
        frames=len(frames),
        sequence_duration_s=round(duration, 3),
        classifier=config.frontend.classification.classifier,
        motion_filter=config.frontend.filter.motion_filter,
        descriptor=config.frontend.verification.descriptor,
        stereo=config.run.stereo,
        reader_warnings=dict(seq.warnings),
        timeshift_cam_imu_s=seq.cam0.timeshift_cam_imu_s,  # t_imu = t_cam + shift; trajectories are on the IMU clock
        inputs=dict(seq.inputs) if seq.inputs else None,
    )
    with RunOutput(out_dir, base) as out:
        loop = _Loop(seq, config, out, duration, observer, view)
        frames_ahead = Prefetcher(pairs, load=load_pair)
        bar = tqdm(total=len(frames), desc="vio run", unit="frame", disable=not config.run.progress, leave=False)
        interrupted = False
        try:
            for (frame, _), (image, right), decode_ms in frames_ahead:
                loop.step(frame, image, decode_ms, right)
                bar.update()
                bar.set_postfix_str(loop.times.current, refresh=False)
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            bar.close()
            frames_ahead.close()
            loop.frontend.close()
            try:
                loop.finish(interrupted)
            finally:
                loop.measure(out.report, duration)
                loop.backend.close()
        out.report.poses_written = out.writer.count
        _warn_if_calibration_wrong(out.report, out_dir)
        failure = run_verdict(out.report)
        if failure is not None:  # the report says why (status, failure_reason); the CLI prints it and exits 3
            raise failure
    return out.report
