"""Reader of the feature-track replay CSV that GTSAM's Python wheel ships (`gtsam/Data/eqvio_processed_30s.csv`).

The file mixes three row types under one header: `meta` (key, value), `imu` (gyro `gx..gz` rad/s, specific force
`ax..az` m/s^2 in the IMU frame) and `vision_feature` (one tracked landmark in one frame, undistorted normalised
`u_norm, v_norm`). `T_ci_*` in the meta rows is the camera pose in the IMU frame (`T_B_C`), quaternion w-first.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mdvio.errors import InputError
from mdvio.eval.trajectory_io import rotations_from_quat
from mdvio.text_files import read_text
from mdvio.types import FrameObservations, ImuBatch

_IMU_COLUMNS = ("gx", "gy", "gz", "ax", "ay", "az")
_FEATURE_COLUMNS = ("frame_idx", "landmark_id", "u_norm", "v_norm")


@dataclass
class TrackFile:
    """The contents of one replay file: IMU stream, per-frame observations and the camera calibration.

    `intrinsics` is `(fx, fy, cx, cy)` in pixels (only used to express pixel noise in normalised units),
    `T_B_C` the 4x4 camera pose in the body (IMU) frame, `meta` every meta key as a string.
    """

    imu: ImuBatch
    frames: list[FrameObservations]
    T_B_C: np.ndarray
    intrinsics: tuple[float, float, float, float]
    meta: dict[str, str] = field(default_factory=dict)


def bundled_eqvio_path() -> Path:
    """Path of the eqvio replay file inside the installed gtsam wheel."""
    import gtsam

    return Path(os.path.dirname(gtsam.__file__)) / "Data" / "eqvio_processed_30s.csv"


def _t_ns(text: str, path: Path, line: int) -> int:
    """Absolute seconds (float text) to integer nanoseconds; rounding keeps 20 Hz / 200 Hz stamps distinct."""
    try:
        return int(round(float(text) * 1e9))
    except ValueError as err:
        raise InputError(f"{path}: line {line}: bad t_abs {text!r}") from err


def _floats(row: dict[str, str], names: tuple[str, ...], path: Path, line: int) -> list[float]:
    try:
        values = [float(row[n]) for n in names]
    except (KeyError, ValueError, TypeError) as err:
        raise InputError(f"{path}: line {line}: bad or missing value in {names}") from err
    if not np.all(np.isfinite(values)):
        raise InputError(f"{path}: line {line}: non-finite value in {names}")
    return values


def _T_B_C_from_meta(meta: dict[str, str], path: Path) -> np.ndarray:
    keys = ("T_ci_tx", "T_ci_ty", "T_ci_tz", "T_ci_qw", "T_ci_qx", "T_ci_qy", "T_ci_qz")
    missing = [k for k in keys if k not in meta]
    if missing:
        raise InputError(f"{path}: meta rows lack the camera extrinsic {missing}")
    tx, ty, tz, qw, qx, qy, qz = (float(meta[k]) for k in keys)
    T_B_C = np.eye(4)
    T_B_C[:3, :3] = rotations_from_quat(np.array([qw, qx, qy, qz]), "wxyz")
    T_B_C[:3, 3] = (tx, ty, tz)
    return T_B_C


def _group_frames(rows: list[tuple[int, int, int, float, float]]) -> list[FrameObservations]:
    """(frame_idx, t_ns, landmark_id, x, y) rows to one FrameObservations per frame, in time order."""
    by_frame: dict[int, list[tuple[int, int, int, float, float]]] = {}
    for r in rows:
        by_frame.setdefault(r[0], []).append(r)
    frames = []
    for idx in sorted(by_frame, key=lambda i: by_frame[i][0][1]):
        group = by_frame[idx]
        frames.append(
            FrameObservations(
                t_ns=group[0][1],
                track_ids=np.array([g[2] for g in group], dtype=np.int64),
                xy=np.array([[g[3], g[4]] for g in group], dtype=float).reshape(-1, 2),
            )
        )
    return frames


def read_track_file(path: str | os.PathLike) -> TrackFile:
    """Read a replay CSV (format_version 1, measurement_space normalized).

    Raises `InputError` naming the file and the problem when it is missing, malformed or in pixel space.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: track file not found")
    meta: dict[str, str] = {}
    imu_t_rows: list[int] = []
    imu_v_rows: list[list[float]] = []
    feats: list[tuple[int, int, int, float, float]] = []
    text = read_text(path)
    reader = csv.DictReader(io.StringIO(text, newline=""))
    if not reader.fieldnames or "row_type" not in reader.fieldnames:
        raise InputError(f"{path}: not a track replay file (no row_type column)")
    for line, row in enumerate(reader, start=2):
        kind = row["row_type"]
        if kind == "meta":
            meta[row["key"]] = row["value"]
        elif kind == "imu":
            imu_t_rows.append(_t_ns(row["t_abs"], path, line))
            imu_v_rows.append(_floats(row, _IMU_COLUMNS, path, line))
        elif kind == "vision_feature":
            f_idx, lm, u, v = _floats(row, _FEATURE_COLUMNS, path, line)
            feats.append((int(f_idx), _t_ns(row["t_abs"], path, line), int(lm), u, v))
    if meta.get("measurement_space", "normalized") != "normalized":
        raise InputError(f"{path}: measurement_space {meta['measurement_space']!r}, only 'normalized' is supported")
    if len(imu_t_rows) < 2 or not feats:
        raise InputError(f"{path}: needs IMU rows and vision_feature rows (found {len(imu_t_rows)} / {len(feats)})")
    imu_t = np.array(imu_t_rows, dtype=np.int64)
    imu_v = np.array(imu_v_rows, dtype=float)
    order = np.argsort(imu_t, kind="stable")
    imu = ImuBatch(imu_t[order], imu_v[order, :3], imu_v[order, 3:])
    fx, fy, cx, cy = (float(meta.get(k, "nan")) for k in ("camera_fx", "camera_fy", "camera_cx", "camera_cy"))
    intrinsics = (fx, fy, cx, cy)
    return TrackFile(imu, _group_frames(feats), _T_B_C_from_meta(meta, path), intrinsics, meta)
