"""Trajectory files: every format reads to the same poses, bad input gives one clear error."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.eval.errors import TrajectoryFileError
from mdvio.eval.evaluate import compare
from mdvio.eval.geodesy import enu_to_geodetic
from mdvio.eval.trajectory_io import TumWriter, read_trajectory, write_tum


@pytest.fixture
def poses(rng):
    n = 50
    t_s = 1403715273.262142976 + np.arange(n) * 0.05
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(rng.normal(0, 0.5, size=(n, 3))).as_matrix()
    T[:, :3, 3] = rng.normal(0, 3.0, size=(n, 3))
    return t_s, T


def _assert_same(traj, t_s, T, atol=1e-8):
    np.testing.assert_allclose(traj.t_s, t_s, atol=1e-6)
    np.testing.assert_allclose(traj.p, T[:, :3, 3], atol=atol)
    if traj.R is not None:
        np.testing.assert_allclose(traj.R, T[:, :3, :3], atol=1e-8)


def test_tum_round_trip_with_comments(tmp_path, poses):
    t_s, T = poses
    path = tmp_path / "est.txt"
    write_tum(path, t_s, T)
    path.write_text("# a comment\n\n" + path.read_text())
    _assert_same(read_trajectory(path), t_s, T)


def test_euroc_csv_is_ns_and_w_first(tmp_path, poses):
    t_s, T = poses
    q_xyzw = Rotation.from_matrix(T[:, :3, :3]).as_quat()
    rows = ["#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z [],v_x,v_y,v_z"]
    for t, T_i, q in zip(t_s, T, q_xyzw, strict=True):
        p = T_i[:3, 3]
        rows.append(f"{round(t * 1e9)},{p[0]:.12f},{p[1]:.12f},{p[2]:.12f},{q[3]},{q[0]},{q[1]},{q[2]},0,0,0")
    path = tmp_path / "data.csv"
    path.write_text("\n".join(rows) + "\n")
    _assert_same(read_trajectory(path), t_s, T)


def test_kitti_needs_and_uses_a_times_file(tmp_path, poses):
    t_s, T = poses
    path, times = tmp_path / "poses.txt", tmp_path / "times.txt"
    np.savetxt(path, T[:, :3, :].reshape(-1, 12), fmt="%.12f")
    np.savetxt(times, t_s, fmt="%.9f")
    with pytest.raises(TrajectoryFileError, match="times file"):
        read_trajectory(path)
    _assert_same(read_trajectory(path, times_path=times), t_s, T)


def test_rtk_xyz_and_llh_give_the_same_errors(tmp_path, poses):
    t_s, T = poses
    xyz = tmp_path / "rtk_xyz.csv"
    body = "".join(f"{t:.9f}, {p[0]}, {p[1]}, {p[2]}\n" for t, p in zip(t_s, T[:, :3, 3], strict=True))
    xyz.write_text("timestamp, x, y, z\n" + body)
    traj_xyz = read_trajectory(xyz)
    assert traj_xyz.R is None
    _assert_same(traj_xyz, t_s, T)
    lat, lon, alt = enu_to_geodetic(T[:, :3, 3], origin=(47.0, 8.0, 400.0))
    llh = tmp_path / "rtk_llh.csv"
    llh.write_text(
        "timestamp, lat, lon, alt\n"
        + "".join(f"{t:.9f}, {a:.12f}, {b:.12f}, {c:.6f}\n" for t, a, b, c in zip(t_s, lat, lon, alt, strict=True))
    )
    traj_llh = read_trajectory(llh)
    np.testing.assert_allclose(traj_llh.p, T[:, :3, 3] - T[0, :3, 3], atol=1e-3)  # ENU at the first fix
    est = read_trajectory(xyz)
    assert compare(traj_llh, est, "se3").summary["ate"]["rmse"] < 1e-3


def test_nanosecond_tum_timestamps_are_detected(tmp_path, poses):
    t_s, T = poses
    path = tmp_path / "ns.txt"
    write_tum(path, t_s, T)
    lines = [ln.split() for ln in path.read_text().splitlines() if not ln.startswith("#")]
    path.write_text("".join(f"{round(float(r[0]) * 1e9)} {' '.join(r[1:])}\n" for r in lines))
    np.testing.assert_allclose(read_trajectory(path).t_s, t_s, atol=1e-6)


def test_writer_flushes_every_pose(tmp_path, poses):
    t_s, T = poses
    path = tmp_path / "live.txt"
    writer = TumWriter(path).__enter__()
    for k in range(3):
        writer.write(t_s[k], T[k])
    assert len(read_trajectory(path)) == 3  # readable before close: an interrupt loses nothing
    writer.close()


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", r":2: 7 columns, expected 8"),
        ("1 0 0 0 0 0 0 1\n2 0 nan 0 0 0 0 1\n", r":2: NaN"),
        ("1 0 0 0 0 0 0 1\n3 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n", r":3: timestamps not strictly increasing"),
        ("1 0 0 0 0 0 0 1\n2 0 0 0 x 0 0 1\n", r":2: not a number"),
        ("# only a comment\n", "no poses"),
        ("1 0 0 0 0 0 0 0\n2 0 0 0 0 0 0 1\n", "zero quaternion"),
        ("1 2 3\n", "cannot tell the format"),
    ],
)
def test_bad_files_raise_one_clear_error(tmp_path, content, match):
    path = tmp_path / "bad.txt"
    path.write_text(content)
    with pytest.raises(TrajectoryFileError, match=match) as err:
        read_trajectory(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(TrajectoryFileError, match="no such file"):
        read_trajectory(tmp_path / "absent.txt")


def test_tum_writer_counts_what_is_on_disk_after_close(tmp_path):
    writer = TumWriter(tmp_path / "traj.txt")
    with writer:
        for i in range(3):
            writer.write(0.1 * i, np.eye(4))
        writer.count -= 1  # what an interrupt between a line's write and its count leaves
    assert writer.count == 3 == len(read_trajectory(tmp_path / "traj.txt"))


def test_comparing_with_an_empty_trajectory_is_an_evaluation_error():
    from mdvio.eval.errors import EvaluationError
    from mdvio.eval.trajectory import Trajectory

    empty = Trajectory(np.zeros(0), np.zeros((0, 4, 4)))
    with pytest.raises(EvaluationError, match="ground truth holds no poses"):
        compare(empty, empty)
