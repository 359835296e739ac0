"""Write the EuRoC/ASL layout: camera `data.csv` + PNGs, `imu0/data.csv`, `state_groundtruth_estimate0/data.csv`
(p, q wxyz, v, b_w, b_a), and a TUM copy of the ground truth. Output is byte-for-byte deterministic."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mdvio.errors import MdvioError
from mdvio.eval.trajectory_io import quat_wxyz
from mdvio.types import ImuBatch

CAM_HEADER = "#timestamp [ns],filename\n"
IMU_HEADER = (
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n"
)
GT_HEADER = (
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
    "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
    "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n"
)


def _rows(t_ns: np.ndarray, values: np.ndarray) -> str:
    """CSV rows `t_ns,v0,v1,...` with round-trip exact floats."""
    return "".join(
        f"{int(t)}," + ",".join(repr(float(x)) for x in row) + "\n" for t, row in zip(t_ns, values, strict=True)
    )


def write_png(path: Path, image: np.ndarray) -> None:
    """Write a uint8 image as PNG (fixed compression, so the bytes depend on the pixels only)."""
    if not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 3]):
        raise MdvioError(f"{path}: could not write the image")


def write_camera_csv(cam_dir: Path, t_ns: np.ndarray) -> None:
    """`camN/data.csv` listing `<t_ns>.png` for every stamp."""
    (cam_dir / "data.csv").write_text(CAM_HEADER + "".join(f"{int(t)},{int(t)}.png\n" for t in t_ns))


def write_imu_csv(imu_dir: Path, imu: ImuBatch) -> None:
    """`imu0/data.csv`: gyro then accel, body frame."""
    imu_dir.mkdir(parents=True, exist_ok=True)
    (imu_dir / "data.csv").write_text(IMU_HEADER + _rows(imu.t_ns, np.hstack([imu.gyro, imu.accel])))


def write_groundtruth_csv(
    gt_dir: Path, t_ns: np.ndarray, T_W_B: np.ndarray, v_W: np.ndarray, bias_gyro: np.ndarray, bias_accel: np.ndarray
) -> None:
    """`state_groundtruth_estimate0/data.csv`: `t_ns, p_W, q_W_B (w, x, y, z), v_W, b_w, b_a` per row."""
    gt_dir.mkdir(parents=True, exist_ok=True)
    values = np.hstack([T_W_B[:, :3, 3], quat_wxyz(T_W_B[:, :3, :3]), v_W, bias_gyro, bias_accel])
    (gt_dir / "data.csv").write_text(GT_HEADER + _rows(t_ns, values))
