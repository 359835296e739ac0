"""A finished run as view records (`vio view`): its trajectories, its report's events, the ground truth and, when
the sequence is given, its images with each pose at its frame; or a `vio batch` folder's runs side by side."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from mdvio.datasets.sequence import Sequence
from mdvio.errors import InputError
from mdvio.eval.align import alignment
from mdvio.eval.associate import associate
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.types import StateEstimate
from mdvio.vio.viewer.events import (
    BackendView,
    CameraSetup,
    EventView,
    FrameView,
    TrajectoryView,
    ViewItem,
)
from mdvio.vio.viewer.groundtruth import MAX_DT_S, aligned_groundtruth

TRAJECTORIES = (("causal", "trajectory.txt"), ("smoothed", "trajectory_smoothed.txt"))


def is_batch_folder(folder: Path) -> bool:
    """Whether `folder` is a `vio batch` output (its runs under `runs/SEQUENCE/VARIANT/`)."""
    return (folder / "runs").is_dir() and not (folder / "trajectory.txt").exists()


def read_report(run_dir: Path) -> dict:
    """The run's `report.json` as a plain dict ({} when there is none)."""
    path = run_dir / "report.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f"{path}: not a readable report ({err})") from None


def _trajectory(path: Path) -> Trajectory | None:
    if not path.is_file() or path.stat().st_size == 0:
        return None
    return read_trajectory(path, "tum")


def _whole(name: str, traj: Trajectory) -> TrajectoryView:
    return TrajectoryView(name, np.rint(traj.t_s * 1e9).astype(np.int64), traj.as_T())


def _states(traj: Trajectory, keyframes: bool) -> list[StateEstimate]:
    return [
        StateEstimate(int(round(t * 1e9)), T, is_keyframe=keyframes) for t, T in zip(traj.t_s, traj.as_T(), strict=True)
    ]


def _events(report: dict, t0_ns: int) -> Iterator[EventView]:
    backend = report.get("backend") or {}
    for failure in backend.get("failures") or []:
        text = f"{failure.get('detail', '')} -> {failure.get('action', '')}"
        yield EventView(t0_ns + round(float(failure.get("t_s", 0.0)) * 1e9), str(failure.get("kind")), text)


def _groundtruth(seq: Sequence | None) -> Trajectory | None:
    truth = None if seq is None else seq.groundtruth
    return None if truth is None else Trajectory.from_T(truth.t_ns * 1e-9, truth.T_W_B)


def run_records(
    run_dir: Path, seq: Sequence | None = None, max_frames: int | None = None
) -> Iterator[ViewItem | CameraSetup]:
    """One run's records. With its sequence: the camera, every frame's image and the poses of the frames up to
    it (as the live view showed them, without the frontend's corners), then the ground truth; without: the
    whole trajectories."""
    report = read_report(run_dir)
    causal = _trajectory(run_dir / "trajectory.txt")
    smoothed = _trajectory(run_dir / "trajectory_smoothed.txt")
    if causal is None and smoothed is None:
        raise InputError(f"{run_dir}: no trajectory.txt or trajectory_smoothed.txt (not a `vio run` folder?)")
    if seq is None:
        for name, traj in (("causal", causal), ("smoothed", smoothed)):
            if traj is not None:
                yield _whole(name, traj)
        t0_ns = round(float((causal or smoothed).t_s[0]) * 1e9)  # type: ignore[union-attr]
    else:
        yield from _replay(seq, causal, smoothed, float(report.get("timeshift_cam_imu_s") or 0.0), max_frames)
        t0_ns = seq.frames(0)[0].t_ns
    yield from _events(report, t0_ns)
    truth, est = _groundtruth(seq), causal or smoothed
    if truth is not None and est is not None:
        shown = aligned_groundtruth(truth, est)
        if shown is not None:
            yield shown


def _replay(
    seq: Sequence, causal: Trajectory | None, smoothed: Trajectory | None, shift_s: float, max_frames: int | None
) -> Iterator[ViewItem | CameraSetup]:
    camera = seq.cam0.camera
    yield CameraSetup(camera.K, camera.width, camera.height, seq.cam0.T_B_C)
    states = _states(causal, False) if causal is not None else []
    keyframes = _states(smoothed, True) if smoothed is not None else []
    i_state = i_kf = 0
    empty2, empty = np.zeros((0, 2), np.float32), np.zeros(0, np.int64)
    for index, frame in enumerate(seq.frames(0)[:max_frames]):
        image = cv2.imread(str(frame.path), cv2.IMREAD_GRAYSCALE)
        if image is None:
            continue
        yield FrameView(index, frame.t_ns, image, empty2, empty, empty.astype(bool), empty, empty2, 0, {}, {})
        t_imu_ns = frame.t_ns + round(shift_s * 1e9)  # the trajectories are on the IMU clock
        new_states, new_kfs = [], []
        while i_state < len(states) and states[i_state].t_ns <= t_imu_ns:
            new_states.append(states[i_state])
            i_state += 1
        while i_kf < len(keyframes) and keyframes[i_kf].t_ns <= t_imu_ns:
            new_kfs.append(keyframes[i_kf])
            i_kf += 1
        if new_states or new_kfs:
            yield BackendView(index, frame.t_ns, new_states, new_kfs, None)


def batch_records(batch_dir: Path) -> Iterator[ViewItem]:
    """A `vio batch` folder's runs: each sequence's ground truth (when its recording is still where the report
    says) and every variant's trajectories aligned onto it as `vio eval` aligns them (se3), side by side under
    `SEQUENCE/VARIANT/causal|smoothed`; unaligned when the sequence has no ground truth."""
    from mdvio.datasets.open_sequence import open_sequence

    runs = sorted(p for p in (batch_dir / "runs").glob("*/*") if p.is_dir())
    if not runs:
        raise InputError(f"{batch_dir}: no runs under runs/SEQUENCE/VARIANT/")
    truths: dict[str, Trajectory | None] = {}
    for run_dir in runs:
        name = f"{run_dir.parent.name}/{run_dir.name}"
        report = read_report(run_dir)
        where = report.get("sequence")
        if run_dir.parent.name not in truths:
            seq = open_sequence(where) if where and Path(where).exists() else None
            truths[run_dir.parent.name] = truth = _groundtruth(seq)
            if truth is not None:
                yield _whole(f"{run_dir.parent.name}/groundtruth", truth)
        truth = truths[run_dir.parent.name]
        for what, file in TRAJECTORIES:
            traj = _trajectory(run_dir / file)
            if traj is None:
                continue
            if truth is not None:
                traj = _onto(traj, truth)
            yield _whole(f"{name}/{what}", traj)


def _onto(est: Trajectory, truth: Trajectory) -> Trajectory:
    """`est` moved onto `truth` by the se3 fit on their time-associated pairs (unchanged with under 3 pairs)."""
    gt_idx, est_idx = associate(truth.t_s, est.t_s, MAX_DT_S)
    if len(gt_idx) < 3:
        return est
    s, R, t = alignment(est.p[est_idx], truth.p[gt_idx], "se3")
    return est.transformed(s, R, t)
