"""One pair of a batch (a sequence run with a variant): what it is, whether its folder already holds it, running it,
and its row of the results table.

A pair is finished when its folder holds a `report.json` of status ok and the `job.json` the run wrote after it,
naming the same input, variant and configuration: an interrupted, failed or differently configured pair reruns.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from mdvio.errors import MdvioError
from mdvio.tunables import replaced
from mdvio.vio.config import PipelineConfig
from mdvio.vio.report.output import write_json_atomic
from mdvio.vio.report.run_report import RunReport, ScoreError, read_report
from mdvio.vio.studies.sequences import Sequence
from mdvio.vio.studies.variants import Variant

JOB_FILE = "job.json"
REPORT_FILE = "report.json"
# what a pair's folder holds when it is finished (copied back from a remote worker)
RUN_FILES = ("report.json", "trajectory.txt", "trajectory_smoothed.txt", JOB_FILE)
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@dataclass(frozen=True)
class Job:
    """One sequence x variant pair: its input, variant, output folder and configuration (the variant's switches in)."""

    sequence: Sequence
    variant: Variant
    out_dir: Path
    config: PipelineConfig

    def description(self) -> dict:
        """What makes two runs the same run (JSON-ready): the input, the variant and every configuration value."""
        config = dataclasses.asdict(self.config)
        config["run"].pop("progress", None)  # display only
        return json.loads(
            json.dumps(
                {"sequence": str(self.sequence.path), "variant": self.variant.key, "config": config}, default=str
            )
        )


def _read_json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def read_run_report(path: Path) -> RunReport | None:
    """The report in the file `path`, or None when it is missing or is not a report (e.g. half written)."""
    try:
        return read_report(path.read_text())
    except (OSError, ValueError):
        return None


def finished_report(job: Job) -> RunReport | None:
    """The report of the job's finished run in its folder, or None when it has to run (again)."""
    report = read_run_report(job.out_dir / REPORT_FILE)
    if report is None or report.status != "ok":
        return None
    return report if _read_json(job.out_dir / JOB_FILE) == job.description() else None


def set_threads(threads: int | None) -> None:
    """Give this process `threads` compute threads (torch, OpenCV, OpenMP of libraries loaded from now on)."""
    if not threads:
        return
    import cv2
    import torch

    for name in THREAD_VARIABLES:
        os.environ[name] = str(threads)
    torch.set_num_threads(threads)
    cv2.setNumThreads(threads)


def run_job(job: Job, threads: int | None = None, folder: Path | None = None) -> dict:
    """Run the pair into `folder` (default: its own folder, emptied first) as `vio run` does; return its row.

    Any error of the run becomes a failed row with the one-line reason; an interrupt is not caught.
    """
    folder = folder or job.out_dir
    set_threads(threads)
    config = job.config
    if threads:  # MD-Net sets its own thread count when it loads: the worker's share
        config = dataclasses.replace(config, frontend=replaced(config.frontend, inference={"torch_threads": threads}))
    try:
        if folder.exists():
            shutil.rmtree(folder)  # an unfinished or outdated result: the pair starts afresh
        folder.mkdir(parents=True)
        from mdvio.vio.pipeline.one_run import run_input

        report = run_input(job.sequence.path, folder, config)
        write_json_atomic(folder / JOB_FILE, job.description())
    except MdvioError as err:
        return failed_row(job, str(err))
    except Exception as err:  # any bug of one run must not stop the batch: its row says what it was
        return failed_row(job, f"{type(err).__name__}: {err}")
    return report_row(job, report)


def run_job_detached(job: Job, threads: int | None = None) -> tuple[dict, dict[str, bytes]]:
    """Run the pair in a temporary folder of this machine (a remote worker's): its row and its files' bytes."""
    with tempfile.TemporaryDirectory(prefix="mdvio-batch-") as tmp:
        folder = Path(tmp) / "run"
        row = run_job(job, threads, folder)
        files = {name: (folder / name).read_bytes() for name in RUN_FILES if (folder / name).is_file()}
    if REPORT_FILE in files:  # the report names the pair's own folder, not this worker's temporary one
        text = files[REPORT_FILE].decode()
        files[REPORT_FILE] = text.replace(json.dumps(str(folder))[1:-1], json.dumps(str(job.out_dir))[1:-1]).encode()
        row = report_row(job, read_report(files[REPORT_FILE].decode())) if row["status"] == "ok" else row
    return row, files


def store_files(job: Job, files: dict[str, bytes]) -> None:
    """Write a detached run's files into the pair's folder (the job file last: it marks the pair finished)."""
    if job.out_dir.exists():
        shutil.rmtree(job.out_dir)
    job.out_dir.mkdir(parents=True)
    for name in sorted(files, key=lambda n: n == JOB_FILE):
        (job.out_dir / name).write_bytes(files[name])


def _one_line(text: str) -> str:
    return " ".join(text.split())


def failed_row(job: Job, reason: str, status: str = "failed") -> dict:
    """The row of a pair that has no result: `status` (failed, not run) and the one-line reason."""
    return _base_row(job) | {"status": status, "error": _one_line(reason)}


def _base_row(job: Job) -> dict:
    return {
        "sequence": job.sequence.name,
        "variant": job.variant.key,
        "status": None,
        "ate_rmse_m": None,
        "ate_posyaw_m": None,
        "final_drift_m": None,
        "realtime_factor": None,
        "resets": None,
        "poses": None,
        "frames": None,
        "wall_s": None,
        "error": None,
        "note": None,
        "run_dir": str(job.out_dir),
        "path": str(job.sequence.path),
    }


def report_row(job: Job, report: RunReport) -> dict:
    """The row of a finished pair, from its report (ATE and final drift after se3 alignment)."""
    row = _base_row(job)
    note = None
    if report.eval is None:
        note = "no ground truth"
    elif isinstance(report.eval, ScoreError):
        note = _one_line(report.eval.error)
    score = report.score()
    backend = report.backend_report
    row.update(
        status="ok" if report.status == "ok" else "failed",
        error=None if report.status == "ok" else _one_line(report.status),
        note=note,
        ate_rmse_m=None if score is None else score.se3.ate_rmse_m,
        ate_posyaw_m=None if score is None else score.posyaw.ate_rmse_m,
        final_drift_m=None if score is None else score.se3.final_drift_m,
        realtime_factor=report.realtime_factor,
        resets=None if backend is None else backend.resets,
        poses=report.poses_written,
        frames=report.frames,
        wall_s=report.wall_s,
    )
    return row
