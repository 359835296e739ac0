"""Hostile input to `vio run` and `vio eval`, made at test time from copies of the real excerpt and a synthetic
sequence: what is safe to repair runs on and stays sound, what cannot be used is one line and exit 2 before any
output exists, a run that estimates nothing is exit 3 and status "failed", never "ok"."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.errors import InputError
from mdvio.vio.cli import main
from tests.helpers import shared_path

FAST = ["--classifier", "none", "--descriptor", "orb", "--quiet"]
ORACLE = ["--classifier", "oracle", "--descriptor", "orb", "--quiet"]


def _copy_real(tmp_path: Path) -> Path:
    """cam0 and imu0 of the real excerpt (images linked, CSVs and YAMLs copied) with its ground truth."""
    src, dst = shared_path("euroc_v101_micro"), tmp_path / "real"
    for sensor in ("cam0", "imu0"):
        (dst / "mav0" / sensor).mkdir(parents=True)
        for name in ("data.csv", "sensor.yaml"):
            shutil.copy(src / "mav0" / sensor / name, dst / "mav0" / sensor / name)
    os.symlink(src / "mav0" / "cam0" / "data", dst / "mav0" / "cam0" / "data")
    shutil.copy(src / "groundtruth.txt", dst / "groundtruth.txt")
    return dst


def _rows(csv: Path) -> tuple[list[str], list[str]]:
    lines = csv.read_text().splitlines()
    return [line for line in lines if line.startswith("#")], [line for line in lines if not line.startswith("#")]


def _rewrite(csv: Path, edit) -> None:
    header, rows = _rows(csv)
    csv.write_text("\n".join(header + edit(rows)) + "\n")


def _one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


def _report(out: Path) -> dict:
    return json.loads((out / "report.json").read_text())


# ---------------------------------------------------------------- repaired: the same data as the clean files


def test_a_camera_csv_in_descending_order_is_sorted_back(tmp_path):
    seq = _copy_real(tmp_path)
    _rewrite(seq / "mav0" / "cam0" / "data.csv", lambda rows: rows[::-1])
    repaired, clean = open_euroc(seq), open_euroc(shared_path("euroc_v101_micro"))
    assert [f.t_ns for f in repaired.frames(0)] == [f.t_ns for f in clean.frames(0)]
    assert repaired.warnings["cam0.sorted_rows"] > 0


def test_shuffled_imu_rows_are_sorted_back(tmp_path):
    seq = _copy_real(tmp_path)
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: list(np.random.default_rng(3).permutation(rows)))
    repaired, clean = open_euroc(seq), open_euroc(shared_path("euroc_v101_micro"))
    np.testing.assert_array_equal(repaired.imu.t_ns, clean.imu.t_ns)
    np.testing.assert_array_equal(repaired.imu.accel, clean.imu.accel)
    assert repaired.warnings["imu0.sorted_rows"] > 0


def test_a_few_impossible_imu_samples_are_dropped_and_counted(tmp_path):
    seq = _copy_real(tmp_path)
    glitch = lambda row: ",".join(row.split(",")[:4] + ["1e9", "0", "0"])  # noqa: E731
    _rewrite(
        seq / "mav0" / "imu0" / "data.csv",
        lambda rows: [glitch(r) if 500 <= i < 520 else r for i, r in enumerate(rows)],
    )
    sequence = open_euroc(seq)
    assert sequence.warnings["imu0.out_of_range_sample"] == 20
    assert np.linalg.norm(sequence.imu.accel, axis=1).max() < 50 * 9.81


def test_a_whole_run_on_sorted_back_streams_is_sound(synthetic_dynamic_3s, tmp_path):
    seq = tmp_path / "seq"
    shutil.copytree(synthetic_dynamic_3s, seq)
    _rewrite(seq / "mav0" / "cam0" / "data.csv", lambda rows: rows[::-1])
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: list(np.random.default_rng(5).permutation(rows)))
    assert main(["run", "--sequence", str(seq), "--out", str(tmp_path / "run"), *ORACLE]) == 0
    report = _report(tmp_path / "run")
    assert report["status"] == "ok"
    assert {"cam0.sorted_rows", "imu0.sorted_rows"} <= set(report["health"]["input_warnings"])
    assert report["poses_written"] > report["frames"] // 2
    assert report["eval"]["se3"]["ate_rmse_m"] < 0.1


def test_a_stamp_too_long_for_int64_is_a_dropped_row(tmp_path):
    seq = _copy_real(tmp_path)
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: ["9" * 26 + rows[4][rows[4].index(",") :], *rows])
    repaired = open_euroc(seq)
    assert repaired.warnings["imu0.malformed_row"] == 1
    np.testing.assert_array_equal(repaired.imu.t_ns, open_euroc(shared_path("euroc_v101_micro")).imu.t_ns)


def test_a_ground_truth_file_in_descending_order_is_sorted_back(tmp_path):
    seq = _copy_real(tmp_path)
    clean = open_euroc(seq).groundtruth
    _rewrite(seq / "groundtruth.txt", lambda rows: rows[::-1])
    repaired = open_euroc(seq)
    assert clean is not None and repaired.groundtruth is not None
    np.testing.assert_array_equal(repaired.groundtruth.t_ns, clean.t_ns)
    assert repaired.warnings["groundtruth.sorted_rows"] > 0


# ---------------------------------------------------------------- unusable: one line, exit 2, nothing written


def _refused(seq: Path, tmp_path: Path, capsys, *words: str, flags: tuple[str, ...] = ()) -> None:
    out = tmp_path / "out"
    assert main(["run", "--sequence", str(seq), "--out", str(out), *FAST, *flags]) == 2
    _one_line_error(capsys, *words)
    assert not out.exists() or not any(out.iterdir())


def test_imu_stamps_in_microseconds_do_not_overlap_the_camera(tmp_path, capsys):
    seq = _copy_real(tmp_path)
    to_us = lambda row: str(int(row.split(",")[0]) // 1000) + row[row.index(",") :]  # noqa: E731
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: [to_us(r) for r in rows])
    _refused(seq, tmp_path, capsys, "imu0/data.csv", "overlap")


def test_an_all_zero_imu_is_refused(tmp_path, capsys):
    seq = _copy_real(tmp_path)
    zero = lambda row: row.split(",")[0] + ",0,0,0,0,0,0"  # noqa: E731
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: [zero(r) for r in rows])
    _refused(seq, tmp_path, capsys, "imu0/data.csv", "gravity")


def test_many_impossible_imu_samples_are_refused(tmp_path, capsys):
    seq = _copy_real(tmp_path)
    milli_g = lambda row: ",".join(row.split(",")[:4] + [str(float(v) * 1000) for v in row.split(",")[4:]])  # noqa: E731
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: [milli_g(r) for r in rows])
    _refused(seq, tmp_path, capsys, "imu0/data.csv", "physical limits")


def test_max_frames_zero_is_one_line(tmp_path, capsys):
    _refused(_copy_real(tmp_path), tmp_path, capsys, "--max-frames", flags=("--max-frames", "0"))


@pytest.mark.parametrize("victim", ["cam0/data.csv", "imu0/data.csv", "cam0/sensor.yaml", "imu0/sensor.yaml"])
def test_a_non_utf8_byte_is_one_line_naming_the_file(victim, tmp_path, capsys):
    seq = _copy_real(tmp_path)
    path = seq / "mav0" / victim
    data = path.read_bytes()
    path.write_bytes(data[:200] + b"\xff\xfe" + data[200:])
    _refused(seq, tmp_path, capsys, victim, "UTF-8")


def test_eval_of_a_non_utf8_trajectory_is_one_line(tmp_path, capsys):
    gt = shared_path("euroc_v101_micro") / "groundtruth.txt"
    est = tmp_path / "est.txt"
    est.write_bytes(gt.read_bytes()[:300] + b"\x80" + gt.read_bytes()[300:])
    assert main(["eval", "--gt", str(gt), "--est", str(est)]) == 2
    _one_line_error(capsys, str(est), "UTF-8")


def test_out_under_a_file_is_one_line(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    assert main(["run", "--sequence", str(_copy_real(tmp_path)), "--out", str(tmp_path / "afile" / "run"), *FAST]) == 2
    _one_line_error(capsys, "afile")


def test_open_euroc_refuses_what_check_streams_refuses(tmp_path):
    seq = _copy_real(tmp_path)
    _rewrite(seq / "mav0" / "imu0" / "data.csv", lambda rows: rows[:1])
    with pytest.raises(InputError, match="fewer than 2"):
        open_euroc(seq)


def test_a_ground_truth_csv_without_a_usable_row_is_one_line(tmp_path, capsys):
    seq = _copy_real(tmp_path)
    (seq / "groundtruth.txt").unlink()
    (seq / "mav0" / "state_groundtruth_estimate0").mkdir()
    (seq / "mav0" / "state_groundtruth_estimate0" / "data.csv").write_text("garbage\n")
    _refused(seq, tmp_path, capsys, "state_groundtruth_estimate0/data.csv", "ground-truth poses")


# ---------------------------------------------------------------- runs that estimate nothing are not "ok"


def test_all_images_undecodable_is_a_failed_run(tmp_path, capsys):
    seq = _copy_real(tmp_path)
    data = seq / "mav0" / "cam0" / "data"
    data.unlink()
    data.mkdir()
    for row in _rows(seq / "mav0" / "cam0" / "data.csv")[1][:12]:
        (data / row.split(",")[1]).write_bytes(b"not a png")
    _rewrite(seq / "mav0" / "cam0" / "data.csv", lambda rows: rows[:12])
    out = tmp_path / "out"
    assert main(["run", "--sequence", str(seq), "--out", str(out), *FAST]) == 3
    _one_line_error(capsys, "no pose", "undecodable")
    report = _report(out)
    assert report["status"] == "failed" and report["poses_written"] == 0
    assert report["health"]["frames_skipped"]["undecodable_image"] == 12


# ---------------------------------------------------------------- an output that cannot be written


def _small_files_only(limit: int):
    def limit_file_size() -> None:  # a write past `limit` bytes fails with EFBIG, as on a full disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return limit_file_size


@pytest.mark.parametrize("limit", [200, 2500])  # the first report cannot be written / the trajectory fills up
def test_a_write_failure_is_one_line_and_leaves_no_running_report(synthetic_dynamic_3s, tmp_path, limit):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "mdvio.vio.cli", "run", "--sequence", str(synthetic_dynamic_3s), "--out", str(out)]
    done = subprocess.run(
        [*cmd, *ORACLE], capture_output=True, text=True, timeout=300, preexec_fn=_small_files_only(limit)
    )
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and "cannot write" in done.stderr
    assert len([line for line in done.stderr.splitlines() if "error" in line]) == 1, done.stderr
    assert not list(out.glob("*.tmp"))
    assert not (out / "report.json").exists() or _report(out)["status"] != "running"
