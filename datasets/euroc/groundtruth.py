"""Ground truth of an EuRoC/ASL sequence: `state_groundtruth_estimate0/data.csv`, or a TUM `groundtruth.txt`.

ASL rows are `t_ns, p_W (3), q_W_S (w, x, y, z), v_W (3), bias_gyro (3), bias_accel (3)`; quaternions are w-first
on disk and converted here. The TUM fallback (`t_s x y z qx qy qz qw`, beside `mav0/`) has no velocity or biases:
`v_W` is the finite-difference velocity and the biases are NaN.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from mdvio.calib.transform import inv_T, validate_T
from mdvio.calib.yaml_fields import load_yaml, require_matrix
from mdvio.datasets.euroc.csv_files import count, drop_nonfinite, fits_int64, order_rows, parse_numbers, read_rows
from mdvio.errors import InputError
from mdvio.eval.trajectory_io import rotations_from_quat
from mdvio.text_files import read_text

GT_SENSOR = "groundtruth"
TUM_FILENAME = "groundtruth.txt"


@dataclass
class GroundTruth:
    """Body states: `t_ns (N,)`, `T_W_B (N, 4, 4)`, `v_W (N, 3)`, `bias_gyro (N, 3)`, `bias_accel (N, 3)`.

    `source` is `"asl"` (all fields measured) or `"tum"` (v_W by finite differences, biases NaN).
    """

    t_ns: np.ndarray
    T_W_B: np.ndarray
    v_W: np.ndarray
    bias_gyro: np.ndarray
    bias_accel: np.ndarray
    source: str = "asl"

    def __len__(self) -> int:
        return len(self.t_ns)


def _poses(p_W: np.ndarray, q: np.ndarray, order: str) -> np.ndarray:
    T = np.tile(np.eye(4), (len(p_W), 1, 1))
    if len(p_W):
        T[:, :3, :3] = rotations_from_quat(q, order)
        T[:, :3, 3] = p_W
    return T


def _T_B_S(gt_dir: Path) -> np.ndarray:
    """The ground-truth sensor's pose in the body (`T_BS` of its sensor.yaml; identity when there is none)."""
    path = gt_dir / "sensor.yaml"
    if not path.is_file():
        return np.eye(4)
    doc = load_yaml(path)
    return validate_T(require_matrix(doc, "T_BS", path), f"{path}: field 'T_BS'") if "T_BS" in doc else np.eye(4)


def read_asl_groundtruth(gt_dir: Path, warnings: Counter) -> GroundTruth:
    """`state_groundtruth_estimate0/data.csv`, expressed for the body (`T_W_B = T_W_S @ inv(T_B_S)`)."""
    t_ns, fields = read_rows(gt_dir / "data.csv", 16, GT_SENSOR, warnings)
    t_ns, values = parse_numbers(t_ns, fields, 16, GT_SENSOR, warnings)
    keep = order_rows(t_ns, GT_SENSOR, warnings)
    t_ns, values = t_ns[keep], values[keep]
    if len(t_ns) < 2:
        raise InputError(f"{gt_dir / 'data.csv'}: fewer than 2 usable ground-truth poses")
    T_W_S = _poses(values[:, 0:3], values[:, 3:7], "wxyz")
    T_W_B = T_W_S @ inv_T(_T_B_S(gt_dir))
    return GroundTruth(t_ns, T_W_B, values[:, 7:10], values[:, 10:13], values[:, 13:16], source="asl")


def _seconds_to_ns(text: str) -> int:
    """Decimal seconds as exact integer ns (float64 would lose ~100 ns at EuRoC's 1.4e9 s)."""
    return int(Decimal(text) * 1_000_000_000)


def read_tum_groundtruth(path: Path, warnings: Counter) -> GroundTruth:
    """A TUM trajectory `t_s x y z qx qy qz qw` (space separated, `#` comments) as body ground truth."""
    t_ns, rows = [], []
    text = read_text(path)
    for line in text.splitlines():
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        try:
            stamp, values = _seconds_to_ns(parts[0]), [float(v) for v in parts[1:8]]
        except (InvalidOperation, ValueError):
            stamp, values = None, []
        if stamp is None or not fits_int64(stamp) or len(values) != 7:
            count(warnings, f"{GT_SENSOR}.malformed_row", 1)
            continue
        t_ns.append(stamp)
        rows.append(values)
    t_ns, values = drop_nonfinite(np.asarray(t_ns, dtype=np.int64), np.reshape(rows, (-1, 7)), GT_SENSOR, warnings)
    keep = order_rows(t_ns, GT_SENSOR, warnings)
    t_ns, values = t_ns[keep], values[keep]
    if len(t_ns) < 2:
        raise InputError(f"{path}: fewer than 2 usable ground-truth poses")
    t_s = (t_ns - t_ns[0]) * 1e-9
    v_W = np.gradient(values[:, :3], t_s, axis=0)
    nan3 = np.full((len(t_ns), 3), np.nan)
    return GroundTruth(t_ns, _poses(values[:, :3], values[:, 3:7], "xyzw"), v_W, nan3, nan3.copy(), source="tum")


def read_groundtruth(mav0: Path, warnings: Counter) -> GroundTruth | None:
    """The sequence's ground truth: ASL `data.csv` first, then a TUM `groundtruth.txt` beside `mav0/`, else None."""
    gt_dir = mav0 / "state_groundtruth_estimate0"
    if (gt_dir / "data.csv").is_file():
        return read_asl_groundtruth(gt_dir, warnings)
    tum = mav0.parent / TUM_FILENAME
    if tum.is_file():
        count(warnings, f"{GT_SENSOR}.from_tum", 1)
        return read_tum_groundtruth(tum, warnings)
    return None
