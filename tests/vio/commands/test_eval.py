"""`vio eval` as a user runs it: JSON equal to evo on real estimates, RTK ground truth, plots, clean errors."""

import json
import subprocess
import sys

import pytest

from mdvio.eval.geodesy import enu_to_geodetic
from mdvio.eval.report import json_safe
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main
from tests.helpers import evo_ape, shared_path


def _vio(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mdvio.vio.cli", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("seq", ["V1_02", "MH_04"])
@pytest.mark.parametrize("align", ["se3", "sim3"])
def test_json_ate_equals_evo_on_real_estimates(seq, align):
    cases = shared_path("acceptance", "eval_cases")
    gt, est = cases / f"{seq}_gt.txt", cases / f"{seq}_est.txt"
    proc = _vio("eval", "--gt", str(gt), "--est", str(est), "--align", align, "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["align"] == align and result["pairs"] == len(read_trajectory(est))
    assert result["ate"]["rmse"] == pytest.approx(evo_ape(gt, est, sim3=align == "sim3"), abs=1e-4)
    assert (result["scale"] != 1.0) == (align == "sim3")


def test_rtk_llh_ground_truth_gives_the_metric_rmse(tmp_path, capsys):
    cases = shared_path("acceptance", "eval_cases")
    gt_path, est_path = cases / "V1_02_gt.txt", cases / "V1_02_est.txt"
    gt = read_trajectory(gt_path)
    lat, lon, alt = enu_to_geodetic(gt.p, origin=(47.3769, 8.5417, 408.0))
    rtk = tmp_path / "rtk.csv"
    rows = (f"{t:.6f}, {a:.11f}, {b:.11f}, {c:.5f}\n" for t, a, b, c in zip(gt.t_s, lat, lon, alt, strict=True))
    rtk.write_text("timestamp, lat, lon, alt\n" + "".join(rows))
    metric = {}
    for name, gt_file in (("metric", gt_path), ("rtk", rtk)):
        assert main(["eval", "--gt", str(gt_file), "--est", str(est_path), "--json"]) == 0
        metric[name] = json.loads(capsys.readouterr().out)
    assert metric["rtk"]["ate"]["rmse"] == pytest.approx(metric["metric"]["ate"]["rmse"], abs=1e-3)
    assert metric["rtk"]["rpe"]["rot_deg"] is None  # position-only ground truth


def test_out_writes_json_and_plots(synthetic_pair, tmp_path, capsys):
    gt, est = synthetic_pair
    out = tmp_path / "result"
    assert main(["eval", "--gt", str(gt), "--est", str(est), "--align", "posyaw", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    saved = json.loads((out / "eval.json").read_text())
    assert f"{saved['ate']['rmse']:.4f}" in table
    assert saved["pairs"] == len(read_trajectory(est))  # 10 Hz estimate fully matched to 200 Hz ground truth
    for png in ("trajectory_top.png", "ate_over_time.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def _write(path, text):
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("gt_text", "est_text", "message"),
    [
        (None, "1 0 0 0 0 0 0 1\n", "no such file"),
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", "1 0 0 0 0 0 0 1\n", "columns"),
        ("1 0 0 0 0 0 0 1\n2 nan 0 0 0 0 0 1\n", "1 0 0 0 0 0 0 1\n", "NaN"),
        ("2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "1 0 0 0 0 0 0 1\n", "not strictly increasing"),
        ("1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n3 0 1 0 0 0 0 1\n", "50 0 0 0 0 0 0 1\n51 0 0 0 0 0 0 1\n", "overlap"),
        (
            "".join(f"{t} 1 1 1 0 0 0 1\n" for t in range(10)),
            "".join(f"{t} 1 1 1 0 0 0 1\n" for t in range(10)),
            "degenerate",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, gt_text, est_text, message):
    gt = str(tmp_path / "missing.txt") if gt_text is None else _write(tmp_path / "gt.txt", gt_text)
    est = _write(tmp_path / "est.txt", est_text)
    proc = _vio("eval", "--gt", gt, "--est", est)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_help_lists_commands():
    proc = _vio("--help")
    assert proc.returncode == 0 and "eval" in proc.stdout
    assert _vio("eval", "--help").returncode == 0


@pytest.mark.parametrize(
    ("flags", "what"),
    [
        (["--rpe-delta", "0"], "rpe_delta"),
        (["--rpe-delta", "nan"], "rpe_delta"),
        (["--n-align", "-3"], "n_align"),
        (["--max-dt", "-1"], "max_dt"),
    ],
)
def test_settings_outside_their_range_are_one_line_and_exit_2(synthetic_pair, flags, what, capsys):
    gt, est = synthetic_pair
    assert main(["eval", "--gt", str(gt), "--est", str(est), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and what in err


def test_out_that_is_a_file_is_one_line_and_exit_2(synthetic_pair, tmp_path, capsys):
    gt, est = synthetic_pair
    a_file = tmp_path / "eval_here"
    a_file.write_text("")
    assert main(["eval", "--gt", str(gt), "--est", str(est), "--out", str(a_file)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_json_safe_turns_non_finite_numbers_into_null():
    summary = {"ate": {"rmse": float("nan"), "max": float("inf")}, "pairs": 3, "rpe": [1.5, float("-inf")]}
    text = json.dumps(json_safe(summary), allow_nan=False)
    assert json.loads(text) == {"ate": {"rmse": None, "max": None}, "pairs": 3, "rpe": [1.5, None]}
