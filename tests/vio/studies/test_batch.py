"""`vio batch` over a folder of sequences: the table holds what single `vio run`s report, an interrupted or killed
batch reruns only the missing pairs, a failure is a row, bad input is one line."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mdvio.vio.cli import main
from tests.helpers import shared_path

VARIANTS = ("orb-on", "mdnet-off")
# each run long enough for the estimator to start (a run without a pose fails: exit 3, a "failed" row)
FRAMES = "  max_frames: 40\n"
COMPARED = ("ate_rmse_m", "ate_posyaw_m", "final_drift_m", "resets", "poses", "frames")


def _config(tmp: Path, text: str) -> Path:
    path = tmp / "config.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, synthetic_dynamic_3s) -> Path:
    """Three short synthetic sequences (in a nested folder) and the real EuRoC excerpt, as links in one folder."""
    from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence

    root = tmp_path_factory.mktemp("dataset")
    (root / "synthetic").mkdir()
    (root / "synthetic" / "dynamic_3s").symlink_to(synthetic_dynamic_3s)
    for seed in (12, 13):
        cfg = SynthConfig("dynamic", seed=seed, duration_s=2.0, cityscapes_every=0)
        generate_sequence(cfg, root / "synthetic" / f"dynamic_2s_seed{seed}", progress=False)
    (root / "euroc_v101_micro").symlink_to(shared_path("euroc_v101_micro"))
    (root / "notes.csv").write_text("a,b\n1,2\n")  # a CSV that is no track file is not a sequence
    return root


@pytest.fixture(scope="module")
def local_batch(dataset, tmp_path_factory) -> tuple[Path, Path]:
    """The batch of the 4 sequences x 2 variants on 2 local workers: (its folder, its config)."""
    tmp = tmp_path_factory.mktemp("batch")
    config = _config(tmp, "run:\n" + FRAMES)
    out = tmp / "out"
    argv = ["batch", "--dataset", str(dataset), "--out", str(out), "--variants", ",".join(VARIANTS)]
    assert main([*argv, "--config", str(config), "--workers", "2", "--quiet"]) == 0
    return out, config


def _rows(out: Path) -> dict[tuple[str, str], dict]:
    return {(r["sequence"], r["variant"]): r for r in json.loads((out / "results.json").read_text())["rows"]}


@pytest.mark.slow
def test_batch_table_numbers_equal_single_vio_runs(local_batch, dataset, tmp_path):
    out, config = local_batch
    rows = _rows(out)
    names = ["euroc_v101_micro", "synthetic/dynamic_2s_seed12", "synthetic/dynamic_2s_seed13", "synthetic/dynamic_3s"]
    assert sorted({seq for seq, _ in rows}) == names and len(rows) == 8
    for (seq, variant), row in rows.items():
        descriptor, switch = variant.split("-")
        single = tmp_path / seq.replace("/", "_") / variant
        argv = ["run", "--sequence", str(dataset / seq), "--out", str(single), "--config", str(config), "--quiet"]
        assert main([*argv, "--descriptor", descriptor, "--motion-filter", switch]) == 0
        report = json.loads((single / "report.json").read_text())
        expected = {
            "ate_rmse_m": report["eval"]["se3"]["ate_rmse_m"],
            "ate_posyaw_m": report["eval"]["posyaw"]["ate_rmse_m"],
            "final_drift_m": report["eval"]["se3"]["final_drift_m"],
            "resets": report["backend"]["resets"],
            "poses": report["poses_written"],
            "frames": report["frames"],
        }
        assert row["status"] == "ok" and {k: row[k] for k in COMPARED} == expected, (seq, variant)
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + 8 + 2 * len(VARIANTS)  # header, pairs, then mean and median of each variant
    table = (out / "results.md").read_text()
    assert "8 of 8 pairs finished ok" in table and table.count("| **mean** |") == 4
    for plot in ("results_ate.png", "results_trajectories.png"):
        assert (out / plot).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_vio_view_shows_every_run_of_a_batch(local_batch, tmp_path):
    """`vio view` on a real batch folder: every pair's trajectory, and each sequence's ground truth, in one
    recording that Rerun's reader loads back."""
    rr = pytest.importorskip("rerun")
    out, _ = local_batch
    rrd = tmp_path / "batch.rrd"
    assert main(["view", str(out), "--rrd", str(rrd)]) == 0
    summary = rr.chunk.RrdReader(rrd).stream().collect().summary()
    runs = [p for p in (out / "runs").glob("*/*") if (p / "trajectory.txt").stat().st_size > 0]
    assert len(runs) == 4 * len(VARIANTS)
    for run in runs:
        assert f"/world/trajectories/{run.parent.name}/{run.name}/causal " in summary, run
    for sequence in {run.parent.name for run in runs}:
        assert f"/world/trajectories/{sequence}/groundtruth " in summary, sequence


@pytest.mark.slow
def test_ray_batch_gives_the_same_table(local_batch, dataset, tmp_path):
    ray = pytest.importorskip("ray")
    from mdvio.vio.config import load_config
    from mdvio.vio.studies.batch import run_batch
    from mdvio.vio.studies.executors import RayExecutor
    from mdvio.vio.studies.sequences import discover_sequences
    from mdvio.vio.studies.variants import parse_variants

    local_out, config = local_batch
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        outcome = run_batch(
            discover_sequences(dataset),
            parse_variants(",".join(VARIANTS)),
            tmp_path,
            load_config(config),
            RayExecutor(None),
            progress=False,
        )
    finally:
        ray.shutdown()
    assert outcome.ran == 8
    local, remote = _rows(local_out), _rows(tmp_path)
    assert local.keys() == remote.keys()
    for key, row in remote.items():
        assert row["status"] == "ok" and {k: row[k] for k in COMPARED} == {k: local[key][k] for k in COMPARED}
        assert (tmp_path / row["run_dir"] / "trajectory.txt").read_text() == (
            local_out / local[key]["run_dir"] / "trajectory.txt"
        ).read_text()


def _finished(out: Path) -> dict[Path, int]:
    """Each finished pair's report and the time it was last written."""
    return {p.parent: (p.parent / "report.json").stat().st_mtime_ns for p in out.glob("runs/*/*/job.json")}


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_killed_batch_reruns_only_the_missing_pairs(synthetic_dynamic_3s, tmp_path, capsys, sig):
    config = _config(tmp_path, "run:\n  classifier: oracle\n" + FRAMES)
    out = tmp_path / "out"
    argv = ["batch", "--dataset", str(synthetic_dynamic_3s), "--out", str(out), "--variants", "orb-on,orb-off,freak-on"]
    argv += ["--config", str(config), "--quiet"]
    # its own session: the signal reaches the batch, its workers and their backends, as Ctrl-C in a terminal does
    proc = subprocess.Popen(
        [sys.executable, "-m", "mdvio.vio.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None and not _finished(out):
        time.sleep(0.02)
    assert proc.poll() is None, "the batch ended before it could be interrupted"
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err[-3000:]
    before = _finished(out)
    assert 1 <= len(before) < 3
    if sig == signal.SIGINT:  # an interrupt still leaves the table of what is done
        assert proc.returncode == 130
        rows = json.loads((out / "results.json").read_text())["rows"]
        assert sorted(r["status"] for r in rows) == sorted(["ok"] * len(before) + ["not run"] * (3 - len(before)))
    capsys.readouterr()
    assert main(argv) == 0
    assert f"3 runs ({len(before)} already finished, {3 - len(before)} run now), 0 failed" in capsys.readouterr().out
    after = _finished(out)
    assert len(after) == 3 and all(after[folder] == mtime for folder, mtime in before.items())
    assert [r["status"] for r in json.loads((out / "results.json").read_text())["rows"]] == ["ok"] * 3


def _worker_pids(pid: int) -> list[int]:
    """The batch's spawned pool workers (not multiprocessing's resource tracker)."""
    children = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        children += [int(c) for c in (task / "children").read_text().split()]
    return [c for c in children if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="finds the worker processes in /proc")
def test_a_killed_worker_costs_only_a_rerun_of_its_pair(synthetic_dynamic_3s, tmp_path):
    config = _config(tmp_path, "run:\n  classifier: oracle\n" + FRAMES)
    out = tmp_path / "out"
    argv = ["batch", "--dataset", str(synthetic_dynamic_3s), "--out", str(out), "--variants", "orb-on,orb-off"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "mdvio.vio.cli", *argv, "--config", str(config), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first = out / "runs" / "dynamic_3s" / "orb-on" / "trajectory.txt"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None and not first.is_file():
        time.sleep(0.02)
    assert proc.poll() is None, "the batch ended before its worker could be killed"
    (worker,) = _worker_pids(proc.pid)
    os.kill(worker, signal.SIGKILL)  # as the out-of-memory killer would
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0 and "2 runs (0 already finished, 2 run now), 0 failed" in stdout, err[-3000:]
    assert [r["status"] for r in json.loads((out / "results.json").read_text())["rows"]] == ["ok", "ok"]


def test_finished_pair_is_not_rerun_unless_its_config_changed(synthetic_dynamic_3s, tmp_path):
    from mdvio.json_record import to_json
    from mdvio.vio.config import PipelineConfig
    from mdvio.vio.report.output import write_json_atomic
    from mdvio.vio.report.run_report import RunReport
    from mdvio.vio.studies.batch import plan_jobs
    from mdvio.vio.studies.jobs import JOB_FILE, finished_report
    from mdvio.vio.studies.sequences import discover_sequences
    from mdvio.vio.studies.variants import parse_variants

    sequences, variants = discover_sequences(synthetic_dynamic_3s), parse_variants("orb-on")
    (job,) = plan_jobs(sequences, variants, tmp_path, PipelineConfig())
    job.out_dir.mkdir(parents=True)
    write_json_atomic(
        job.out_dir / "report.json", to_json(RunReport(sequence="s", frames=3, status="ok", poses_written=3))
    )
    assert finished_report(job) is None  # no job file: the run did not get to its end
    write_json_atomic(job.out_dir / JOB_FILE, job.description())
    assert finished_report(job) == RunReport(sequence="s", frames=3, status="ok", poses_written=3)
    other = PipelineConfig()
    other.backend.window.lag_s += 1.0
    (changed,) = plan_jobs(sequences, variants, tmp_path, other)
    assert changed.out_dir == job.out_dir and finished_report(changed) is None
    write_json_atomic(job.out_dir / "report.json", {"status": "ok"})  # not a report: runs again
    assert finished_report(job) is None
    write_json_atomic(job.out_dir / "report.json", to_json(RunReport(sequence="s", frames=3, status="interrupted")))
    assert finished_report(job) is None


def test_sequences_are_found_under_folders_and_in_list_files(synthetic_dynamic_3s, tmp_path):
    from mdvio.datasets.track_file import bundled_eqvio_path
    from mdvio.vio.studies.sequences import discover_sequences

    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "b" / "seq").symlink_to(synthetic_dynamic_3s)
    (tmp_path / ".hidden").mkdir()
    (tmp_path / ".hidden" / "seq").symlink_to(synthetic_dynamic_3s)
    (tmp_path / "tracks.csv").symlink_to(bundled_eqvio_path())
    (tmp_path / "other.csv").write_text("x,y\n")
    found = discover_sequences(tmp_path)
    assert [(s.name, s.kind) for s in found] == [("a/b/seq", "euroc"), ("tracks", "tracks")]
    listing = tmp_path / "list.txt"
    listing.write_text(f"# two runs of one sequence\n{synthetic_dynamic_3s}\na/b/seq\n")
    assert [s.name for s in discover_sequences(listing)] == ["dynamic_3s", "a/b/seq"]
    listing.write_text("other.csv\n")
    with pytest.raises(Exception, match="list.txt:1: other.csv is not a sequence"):
        discover_sequences(listing)


@pytest.mark.slow
def test_a_bag_with_its_kalibr_files_beside_it_runs_as_its_folder_does(tmp_path):
    from mdvio.datasets.euroc.reader import open_euroc
    from mdvio.datasets.rosbag.writer import BagLayout, write_bag

    excerpt = shared_path("euroc_v101_micro")
    root = tmp_path / "data"
    root.mkdir()
    (root / "folder").symlink_to(excerpt)
    (root / "bags").mkdir()
    write_bag(open_euroc(excerpt), root / "bags" / "flight.bag", BagLayout(max_frames=40))
    assert main(["calib", "--from", "euroc", str(excerpt), "--to", "kalibr", str(root / "bags")]) == 0
    config = _config(tmp_path, "run:\n" + FRAMES)
    argv = ["batch", "--dataset", str(root), "--out", str(tmp_path / "out"), "--variants", "orb-on"]
    assert main([*argv, "--config", str(config), "--quiet"]) == 0
    rows = _rows(tmp_path / "out")
    bag, folder = rows[("bags/flight", "orb-on")], rows[("folder", "orb-on")]
    assert bag["status"] == folder["status"] == "ok"
    assert {k: bag[k] for k in COMPARED} == {k: folder[k] for k in COMPARED}


def test_bad_input_is_one_line(tmp_path, capsys, synthetic_dynamic_3s, monkeypatch):
    (tmp_path / "empty").mkdir()
    base = ["batch", "--out", str(tmp_path / "out"), "--quiet"]
    assert main([*base, "--dataset", str(tmp_path / "empty")]) == 2
    assert "no sequences found" in capsys.readouterr().err
    assert main([*base, "--dataset", str(synthetic_dynamic_3s), "--variants", "sift-on"]) == 2
    assert "variant 'sift-on'" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "ray", None)  # as if ray were not installed
    assert main([*base, "--dataset", str(synthetic_dynamic_3s), "--ray", "local"]) == 2
    err = capsys.readouterr().err
    assert "--ray needs the ray package" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_failing_pair_is_its_row_and_the_others_run(synthetic_dynamic_3s, tmp_path, capsys):
    root = tmp_path / "data"
    (root / "broken" / "mav0").mkdir(parents=True)  # a EuRoC folder without cam0
    (root / "good").symlink_to(synthetic_dynamic_3s)
    config = _config(tmp_path, "run:\n  classifier: oracle\n" + FRAMES)
    argv = ["batch", "--dataset", str(root), "--out", str(tmp_path / "out"), "--variants", "orb-on"]
    assert main([*argv, "--config", str(config), "--quiet"]) == 1
    rows = _rows(tmp_path / "out")
    assert rows[("good", "orb-on")]["status"] == "ok"
    broken = rows[("broken", "orb-on")]
    assert broken["status"] == "failed" and "cam0" in broken["error"] and "\n" not in broken["error"]
    assert "broken orb-on: failed:" in capsys.readouterr().out
