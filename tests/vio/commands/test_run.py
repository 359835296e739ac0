"""`vio run` as a user runs it: EuRoC folders (synthetic and real), plots, interrupts, broken input."""

import json
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main
from tests.helpers import shared_path

ORACLE = ["--classifier", "oracle", "--descriptor", "orb", "--quiet"]


def test_run_folder_scores_and_plots(synthetic_dynamic_3s, tmp_path, capsys):
    assert main(["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path), "--plot", *ORACLE]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "ok" and report["motion_filter"] is True
    assert report["eval"]["se3"]["pairs"] == report["poses_written"] > 0
    assert report["eval_smoothed"]["se3"]["pairs"] == report["smoothed_poses_written"] > 0
    assert (tmp_path / "trajectory.png").read_bytes()[:4] == b"\x89PNG"
    lengths = report["frontend"]["track_length_frames"]  # 3 s = 60 frames: no track is longer
    assert lengths["tracks"] > 0 and 1 <= lengths["mean"] <= lengths["observation_weighted_mean"] <= 61
    assert "ATE RMSE vs the sequence's ground truth" in capsys.readouterr().out


def test_motion_filter_off_keeps_moving_corners(synthetic_dynamic_3s, tmp_path):
    argv = ["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path), "--motion-filter", "off"]
    assert main([*argv, *ORACLE]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["motion_filter"] is False and sum(report["frontend"]["filter_dropped"].values()) == 0
    assert report["frontend"]["kept_true_class"]["moving"] > 0.02


def test_kept_corners_are_scored_against_the_labels(synthetic_dynamic_3s, tmp_path):
    argv = ["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path), "--motion-evidence", "off"]
    assert main([*argv, *ORACLE]) == 0
    frontend = json.loads((tmp_path / "report.json").read_text())["frontend"]
    kept = frontend["kept_true_class"]
    assert kept["corners_labelled"] + kept["corners_void"] == frontend["corners_kept"]
    assert kept["unstable"] + kept["moving"] + kept["static"] == pytest.approx(1.0, abs=1e-3)
    # the oracle reads the same labels (a 5x5 window): only corners next to a silhouette slip through
    assert kept["static"] > 0.97
    # the street's motion truth scores what the estimator used: the class oracle drops every parked car
    assert kept["used_observations"] > 0 and kept["static_movable_used"] == 0
    assert 0 <= kept["used_moving_now"] < 0.05


def test_the_motion_oracle_uses_parked_cars_and_no_mover(synthetic_dynamic_3s, tmp_path):
    argv = ["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path), "--motion-evidence", "off"]
    assert main([*argv, "--classifier", "motion-oracle", "--descriptor", "orb", "--quiet"]) == 0
    kept = json.loads((tmp_path / "report.json").read_text())["frontend"]["kept_true_class"]
    assert kept["used_moving_now"] < 0.02
    assert kept["static_movable_used"] > 0.5  # parked cars are static to it (some corners are lost at birth)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_keeps_poses_and_report(synthetic_dynamic_3s, tmp_path, sig):
    cmd = [
        sys.executable,
        "-m",
        "mdvio.vio.cli",
        "run",
        "--sequence",
        str(synthetic_dynamic_3s),
        "--out",
        str(tmp_path),
        *ORACLE,
    ]
    # As from a terminal: a runner that started us in the background may have set SIGINT to "ignore", which
    # children inherit (and then Python installs no KeyboardInterrupt handler).
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    traj_path, deadline = tmp_path / "trajectory.txt", time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if traj_path.exists() and len(traj_path.read_text().splitlines()) > 1:  # the first poses are on disk
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, (proc.returncode, err[-3000:])
    report = json.loads((tmp_path / "report.json").read_text())
    ended = {k: report.get(k) for k in ("status", "frames_processed", "frames", "poses_written")}
    assert report["status"] == "interrupted" and report["frames_processed"] < report["frames"], ended
    assert len(read_trajectory(traj_path)) == report["poses_written"] >= 1
    smoothed_path = tmp_path / "trajectory_smoothed.txt"
    assert len(read_trajectory(smoothed_path)) == report["smoothed_poses_written"] >= 1


def test_corrupt_image_and_imu_gap_complete_with_counted_warnings(synthetic_dynamic_3s, tmp_path):
    seq = tmp_path / "broken"
    shutil.copytree(synthetic_dynamic_3s, seq)
    images = sorted((seq / "mav0" / "cam0" / "data").glob("*.png"))
    images[45].write_bytes(images[45].read_bytes()[:100])  # truncated PNG
    imu_csv = seq / "mav0" / "imu0" / "data.csv"
    lines = imu_csv.read_text().splitlines()
    t0 = int(lines[1].split(",")[0])
    keep = [ln for ln in lines if ln.startswith("#") or not 2.0e9 <= int(ln.split(",")[0]) - t0 < 2.3e9]
    imu_csv.write_text("\n".join(keep) + "\n")  # a 0.3 s IMU gap
    assert main(["run", "--sequence", str(seq), "--out", str(tmp_path / "out"), *ORACLE]) == 0
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["status"] == "ok" and report["undecodable_images"] == 1
    traj = read_trajectory(tmp_path / "out" / "trajectory.txt")
    assert traj.t_s[-1] - t0 * 1e-9 > 2.9  # poses go on after the gap, to the end
    assert report["eval"]["se3"]["ate_rmse_m"] < 1.0


@pytest.mark.parametrize("stereo", [False, True], ids=["mono", "stereo"])
def test_real_excerpt_does_not_drift_while_stationary(tmp_path, stereo):
    excerpt = shared_path("euroc_v101_micro")
    argv = ["run", "--sequence", str(excerpt), "--out", str(tmp_path), "--classifier", "none", "--descriptor", "orb"]
    assert main([*argv, "--quiet"] + (["--stereo"] if stereo else [])) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    traj = read_trajectory(tmp_path / "trajectory.txt")
    assert report["backend"]["init_mode"] == "static" and report["backend"]["resets"] == 0
    assert len(traj) > 80  # 95 frames, less the static-init window
    # The MAV stands still with its motors on (ground truth moves 1.7 cm): no false motion from vibration.
    assert np.linalg.norm(traj.p - traj.p[0], axis=1).max() < 0.03
    assert report["eval"]["se3"]["ate_rmse_m"] < 0.02
    if stereo:  # about half the live tracks are found in cam1 (4 of its images are missing: those frames mono)
        assert report["frontend"]["stereo_matched_per_frame_mean"] > 0.3 * report["frontend"]["tracks_per_frame_mean"]


def test_stereo_without_a_right_camera_is_a_user_error(synthetic_dynamic_3s, tmp_path, capsys):
    argv = ["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path), "--stereo", "--quiet"]
    assert main(argv) == 2
    assert "--stereo needs a second camera" in capsys.readouterr().err


def test_missing_sequence_is_a_user_error(tmp_path, capsys):
    assert main(["run", "--sequence", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    assert "no such file or folder" in capsys.readouterr().err
