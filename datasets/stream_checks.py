"""The one input-validation stage: the camera and IMU streams of an opened sequence, checked before a run writes
anything.

Every provider of a `datasets.sequence.RecordedSequence` (EuRoC folders, bags) ends with `check_streams(seq)`. What
is safe to repair is repaired in place and counted in `seq.warnings` under `"<sensor>.<kind>"`:
- rows out of time order: a stream mostly out of order (a CSV written backwards, shuffled rows) is sorted
  (`.sorted_rows`); a few backwards rows in an ordered stream are dropped (`.backwards_timestamp`);
- repeated timestamps: the first row kept (`.duplicate_timestamp`);
- non-finite IMU samples dropped (`.nan_row`); a few samples beyond physical limits dropped (`.out_of_range_sample`);
- IMU gaps longer than `IMU_SPLIT_GAP_S` inside the camera span are listed in `seq.streams.imu_gaps`: the estimator
  never integrates across one, it re-initialises after it (a split run). Shorter holes are counted (`.short_gap`).
What cannot be used raises a one-line `InputError`: no usable samples or frames, no camera/IMU overlap (e.g. stamps
in other units), many samples beyond physical limits, an accelerometer that reads no gravity at all.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mdvio.datasets.euroc.csv_files import count, order_rows
from mdvio.errors import InputError
from mdvio.stream_limits import IMU_SPLIT_GAP_S
from mdvio.types import ImuBatch

if TYPE_CHECKING:
    from mdvio.datasets.sequence import RecordedSequence

# Physical limits of the IMUs mdvio runs on: consumer and industrial MEMS accelerometers top out at +-16..+-50 g and
# gyros at +-2000 deg/s (~35 rad/s); a sample beyond either is a glitch or the wrong unit, never motion.
MAX_ACCEL_MPS2 = 50 * 9.81
MAX_GYRO_RADPS = 35.0
# A few glitches are dropped; more than this share of the samples means the whole stream is suspect (wrong units).
MAX_OUT_OF_RANGE_SHARE = 0.01
# Holes longer than this many median sample periods are counted as short gaps (dropped samples).
SHORT_GAP_PERIODS = 3.0
# An accelerometer at rest reads gravity and none is in free fall for a whole sequence: below this it is not working.
MIN_PEAK_ACCEL_MPS2 = 1.0
_STATE_KINDS = (".frame_outside_imu", ".short_gap", ".split_gap")


@dataclass
class StreamSummary:
    """What the checks found: rates, the IMU gaps that split the run, the camera/IMU overlap."""

    imu_rate_hz: float
    camera_rate_hz: dict[int, float]
    overlap_s: float
    imu_gaps: list[tuple[int, int]] = field(default_factory=list)  # (last stamp before, first after) ns, IMU clock

    def as_dict(self) -> dict:
        """The summary for report.json (gaps as their start in IMU-clock seconds and their length, s)."""
        return {
            "imu_rate_hz": round(self.imu_rate_hz, 3),
            "camera_rate_hz": {f"cam{c}": round(r, 3) for c, r in self.camera_rate_hz.items()},
            "overlap_s": round(self.overlap_s, 3),
            "imu_gaps": [{"t_ns": a, "gap_s": round((b - a) * 1e-9, 4)} for a, b in self.imu_gaps],
        }


def _median_rate_hz(t_ns: np.ndarray) -> float:
    return 1e9 / float(np.median(np.diff(t_ns))) if len(t_ns) > 1 else 0.0


def _checked_imu(imu: ImuBatch, source: str, warnings: Counter) -> ImuBatch:
    """The IMU in time order without non-finite or impossible samples; InputError when it cannot be used."""
    finite = np.all(np.isfinite(imu.gyro), axis=1) & np.all(np.isfinite(imu.accel), axis=1)
    count(warnings, "imu0.nan_row", (~finite).sum())
    keep = np.flatnonzero(finite)
    keep = keep[order_rows(imu.t_ns[keep], "imu0", warnings)]
    t_ns, gyro, accel = imu.t_ns[keep], imu.gyro[keep], imu.accel[keep]
    if len(t_ns) < 2:
        raise InputError(f"{source}: fewer than 2 usable IMU samples")
    accel_norm, gyro_norm = np.linalg.norm(accel, axis=1), np.linalg.norm(gyro, axis=1)
    bad = (accel_norm > MAX_ACCEL_MPS2) | (gyro_norm > MAX_GYRO_RADPS)
    if bad.sum() > MAX_OUT_OF_RANGE_SHARE * len(t_ns):
        raise InputError(
            f"{source}: {bad.sum()} of {len(t_ns)} IMU samples beyond physical limits (|accel| > {MAX_ACCEL_MPS2:g} "
            f"m/s^2 or |gyro| > {MAX_GYRO_RADPS:g} rad/s): wrong units or a broken log"
        )
    count(warnings, "imu0.out_of_range_sample", bad.sum())
    t_ns, gyro, accel, accel_norm = t_ns[~bad], gyro[~bad], accel[~bad], accel_norm[~bad]
    if len(t_ns) < 2:
        raise InputError(f"{source}: fewer than 2 usable IMU samples")
    if accel_norm.max() < MIN_PEAK_ACCEL_MPS2:
        raise InputError(f"{source}: the accelerometer reads ~0 throughout (no gravity in it): unusable")
    return ImuBatch(t_ns, gyro, accel)


def _imu_gaps(t_ns: np.ndarray, span_ns: tuple[int, int], rate_hz: float, warnings: Counter) -> list[tuple[int, int]]:
    """The holes longer than `IMU_SPLIT_GAP_S` that reach into the camera span; shorter ones are counted."""
    dt = np.diff(t_ns)
    long = np.flatnonzero(dt > IMU_SPLIT_GAP_S * 1e9)
    short = (dt > SHORT_GAP_PERIODS * 1e9 / rate_hz) & (dt <= IMU_SPLIT_GAP_S * 1e9)
    count(warnings, "imu0.short_gap", short.sum())
    gaps = [(int(t_ns[i]), int(t_ns[i + 1])) for i in long if t_ns[i + 1] > span_ns[0] and t_ns[i] < span_ns[1]]
    count(warnings, "imu0.split_gap", len(gaps))
    return gaps


def _checked_frames(seq: RecordedSequence) -> None:
    for cam, frames in seq.frame_lists.items():
        t_ns = np.array([f.t_ns for f in frames], dtype=np.int64)
        seq.frame_lists[cam] = [frames[i] for i in order_rows(t_ns, f"cam{cam}", seq.warnings)]
        if not seq.frame_lists[cam]:
            raise InputError(f"{seq.stream_source(f'cam{cam}')}: no usable frames")


def check_streams(seq: RecordedSequence) -> StreamSummary:
    """Check and repair `seq`'s IMU and frame lists in place, set and return `seq.streams`; InputError when the
    streams cannot be used. Running it again on a checked sequence changes nothing."""
    imu_source = seq.stream_source("imu0")
    seq.imu = _checked_imu(seq.imu, imu_source, seq.warnings)
    _checked_frames(seq)
    t_imu = seq.imu.t_ns
    shift_ns = round(seq.cam0.timeshift_cam_imu_s * 1e9)
    cam0_ns = np.array([f.t_ns for f in seq.frame_lists[0]], dtype=np.int64) + shift_ns
    inside = (cam0_ns >= t_imu[0]) & (cam0_ns <= t_imu[-1])
    if not inside.any():
        raise InputError(
            f"{imu_source}: IMU stamps ({t_imu[0] * 1e-9:.6g}..{t_imu[-1] * 1e-9:.6g} s) never overlap the camera's "
            f"({cam0_ns[0] * 1e-9:.6g}..{cam0_ns[-1] * 1e-9:.6g} s): another clock or unit (both must be ns)?"
        )
    # counts of what the streams are, not of repairs: set, so that checking again does not count them twice
    found: Counter = Counter()
    for cam, frames in seq.frame_lists.items():
        t_cam = np.array([f.t_ns for f in frames], dtype=np.int64) + shift_ns
        count(found, f"cam{cam}.frame_outside_imu", ((t_cam < t_imu[0]) | (t_cam > t_imu[-1])).sum())
    imu_rate = _median_rate_hz(t_imu)
    gaps = _imu_gaps(t_imu, (int(cam0_ns[0]), int(cam0_ns[-1])), imu_rate, found)
    for key in [k for k in seq.warnings if k.endswith(_STATE_KINDS)]:
        del seq.warnings[key]
    seq.warnings.update(found)
    overlap = (min(t_imu[-1], cam0_ns[-1]) - max(t_imu[0], cam0_ns[0])) * 1e-9
    seq.streams = StreamSummary(
        imu_rate_hz=imu_rate,
        camera_rate_hz={c: _median_rate_hz(np.array([f.t_ns for f in fs])) for c, fs in seq.frame_lists.items()},
        overlap_s=max(overlap, 0.0),
        imu_gaps=gaps,
    )
    return seq.streams
