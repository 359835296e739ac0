"""`vio batch`: every sequence x every variant, each a `vio run` with its scoring, into one results table.

Pairs run into `DIR/runs/<sequence>/<variant>/` (a `vio run` output folder each). A pair already finished there
is not run again (see `vio.studies.jobs`), so an interrupted batch continues where it stopped; one pair's failure
is its row's status, never the batch's end. The tables and plots are rewritten at the end, also on an interrupt.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm

from mdvio.vio.config import PipelineConfig
from mdvio.vio.studies.executors import Executor
from mdvio.vio.studies.jobs import Job, failed_row, finished_report, report_row
from mdvio.vio.studies.sequences import Sequence
from mdvio.vio.studies.variants import Variant, variant_config

RUNS_FOLDER = "runs"


@dataclasses.dataclass
class BatchOutcome:
    """What a batch did: every row (job order), how many pairs it found finished and how many it ran."""

    rows: list[dict]
    reused: int
    ran: int


def plan_jobs(
    sequences: list[Sequence], variants: tuple[Variant, ...], out_dir: Path, base: PipelineConfig
) -> list[Job]:
    """One job per sequence x variant (sequence-major), each in `out_dir/runs/<sequence>/<variant key>/`."""
    jobs = []
    for seq in sequences:
        folder = out_dir / RUNS_FOLDER / seq.name.replace("/", "__")
        for variant in variants:
            config = variant_config(base, variant)
            config.run.progress = False  # the batch shows one bar for all pairs
            jobs.append(Job(seq, variant, folder / variant.key, config))
    return jobs


def run_jobs(
    jobs: list[Job],
    executor: Executor,
    progress: bool = True,
    on_row: Callable[[int, dict], None] | None = None,
) -> BatchOutcome:
    """Run the jobs not yet finished in their folders; rows of all of them in job order.

    `on_row(index, row)` is called as each row is known (finished ones first), so a caller keeps the rows of an
    interrupted batch.
    """
    rows: dict[int, dict] = {}
    todo = []
    for index, job in enumerate(jobs):
        report = finished_report(job)
        if report is None:
            todo.append((index, job))
            continue
        rows[index] = report_row(job, report)
        if on_row:
            on_row(index, rows[index])
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="vio batch", unit="run", disable=not progress)
    try:
        for index, row in executor.run(todo):
            rows[index] = row
            if on_row:
                on_row(index, row)
            bar.update()
            bar.set_postfix_str(f"{row['sequence']} {row['variant']}: {row['status']}", refresh=False)
    finally:
        bar.close()
    return BatchOutcome([rows[i] for i in range(len(jobs))], len(jobs) - len(todo), sum(1 for _ in todo))


def _row_from_folder(job: Job) -> dict:
    report = finished_report(job)
    return report_row(job, report) if report else failed_row(job, "the batch stopped before it ran", "not run")


def run_batch(
    sequences: list[Sequence],
    variants: tuple[Variant, ...],
    out_dir: str | Path,
    base: PipelineConfig,
    executor: Executor,
    progress: bool = True,
    header: dict | None = None,
) -> BatchOutcome:
    """Run every pair (those not finished yet) and write results.csv, .md, .json and the plots into `out_dir`."""
    from mdvio.vio.studies.plots import plot_ate, plot_trajectory_grid
    from mdvio.vio.studies.tables import write_results

    out_dir = Path(out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = plan_jobs(sequences, variants, out_dir, base)
    known: dict[int, dict] = {}
    outcome: BatchOutcome | None = None
    tic = time.perf_counter()
    try:
        outcome = run_jobs(jobs, executor, progress, on_row=known.__setitem__)
    finally:  # also on an interrupt: the table of what is done so far (a worker may have finished a pair unseen)
        rows = [known.get(i) or _row_from_folder(job) for i, job in enumerate(jobs)]
        info = {
            "title": f"Batch results: {len(sequences)} sequences x {len(variants)} variants",
            "sequences": [{"name": s.name, "path": str(s.path), "kind": s.kind} for s in sequences],
            "variants": [v.key for v in variants],
            "wall_s": round(time.perf_counter() - tic, 3),
        }
        write_results(rows, out_dir, info | (header or {}))
    plot_ate(rows, out_dir / "results_ate.png")
    plot_trajectory_grid(rows, out_dir, out_dir / "results_trajectories.png")
    return outcome
