"""The motion-filter and descriptor ablation: one sequence, several frontend variants, one table (paper III-V)."""

from __future__ import annotations

from pathlib import Path

from mdvio.eval.errors import MdvioError
from mdvio.eval.evaluate import Comparison, compare
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.config import PipelineConfig
from mdvio.vio.report.output import write_json_atomic
from mdvio.vio.report.run_report import RunReport
from mdvio.vio.studies.batch import run_jobs
from mdvio.vio.studies.executors import Executor, InlineExecutor
from mdvio.vio.studies.jobs import REPORT_FILE, Job, read_run_report
from mdvio.vio.studies.sequences import Sequence, sequence_kind
from mdvio.vio.studies.variants import DESCRIPTORS, MOTION_VARIANTS, Variant, parse_variant, variant_config

__all__ = [
    "ABLATION_VARIANTS",
    "DESCRIPTORS",
    "VARIANTS",
    "Variant",
    "default_variants",
    "parse_variant",
    "run_ablation",
]

# the motion judgements (off, looks, geometry, both, true motion) with MD-Net descriptors, then the descriptors
ABLATION_VARIANTS = (*MOTION_VARIANTS, "orb-on", "freak-on")
VARIANTS = tuple(parse_variant(k) for k in ABLATION_VARIANTS)


def default_variants(sequence: str | Path) -> tuple[Variant, ...]:
    """`VARIANTS`, less the true-motion row where the sequence has no motion truth (`mav0/cam0/moving_now`)."""
    has_truth = (Path(sequence) / "mav0" / "cam0" / "moving_now").is_dir()
    return tuple(v for v in VARIANTS if has_truth or v.classifier != "motion-oracle")


def _row(variant: Variant, status: str, report: RunReport | None, cmp: Comparison | None, error: str | None) -> dict:
    """The variant's row: its score against the given ground truth beside the report's frontend figures."""
    frontend = report.frontend if report is not None else None
    backend = report.backend_report if report is not None else None
    truth = (frontend.kept_true_class if frontend is not None else None) or {}
    return {
        "variant": variant.name,
        "motion_filter": variant.motion_filter,
        "descriptor": variant.descriptor,
        "status": status,
        "ate_rmse_m": None if cmp is None else cmp.summary["ate"]["rmse"],
        "final_drift_m": None if cmp is None else cmp.summary["final_drift_m"],
        "path_length_m": None if cmp is None else cmp.summary["path_length_m"],
        "eval_error": error,
        "ransac_inlier_ratio": None if frontend is None else frontend.ransac_inlier_ratio_mean,
        "corners_kept": None if frontend is None else frontend.corners_kept,
        "corners_dropped": None if frontend is None else frontend.filter_dropped,
        "poses": None if report is None else report.poses_written,
        "realtime_factor": None if report is None else report.realtime_factor,
        "resets": None if backend is None else backend.resets,
        "tracks_per_frame": None if frontend is None else frontend.tracks_per_frame_mean,
        "used_moving_now": truth.get("used_moving_now"),
        "static_movable_used": truth.get("static_movable_used"),
    }


def _score(gt: Trajectory | None, trajectory: Path, align: str) -> tuple[Comparison | None, str | None]:
    if gt is None:
        return None, "no ground truth"
    try:
        return compare(gt, read_trajectory(trajectory, "tum"), align, max_dt=0.005), None
    except MdvioError as err:
        return None, str(err)


def _folder_name(k: int, variant: Variant) -> str:
    return f"{k}_{variant.name.replace(', ', '_').replace(' ', '_')}"


def run_ablation(
    sequence: str | Path,
    out_dir: str | Path,
    base: PipelineConfig,
    gt: Trajectory | None,
    variants: tuple[Variant, ...] = VARIANTS,
    align: str = "se3",
    executor: Executor | None = None,
) -> list[dict]:
    """Run every variant into `out_dir/<n>_<name>/` (a one-sequence batch: a variant already run there with the
    same configuration is kept), score it, and write ablation.json, .md and .png."""
    out_dir, path = Path(out_dir), Path(sequence)
    seq = Sequence(path, sequence_kind(path) or "euroc", path.name)
    jobs = [
        Job(seq, variant, out_dir / _folder_name(k, variant), variant_config(base, variant))
        for k, variant in enumerate(variants)
    ]
    outcome = run_jobs(jobs, executor or InlineExecutor(), progress=False)
    rows, comparisons = [], {}
    for job, batch_row in zip(jobs, outcome.rows, strict=True):
        report = read_run_report(job.out_dir / REPORT_FILE) if batch_row["status"] == "ok" else None
        if report is not None:
            status = report.status
            cmp, error = _score(gt, job.out_dir / "trajectory.txt", align)
        else:
            status, cmp, error = f"{batch_row['status']}: {batch_row['error']}", None, batch_row["error"]
        rows.append(_row(job.variant, status, report, cmp, error))
        if cmp is not None:
            comparisons[job.variant.name] = cmp
    write_json_atomic(out_dir / "ablation.json", {"sequence": str(sequence), "align": align, "rows": rows})
    (out_dir / "ablation.md").write_text(format_markdown(rows, str(sequence), align))
    if comparisons:
        plot_ablation(comparisons, out_dir / "ablation.png")
    return rows


def _fmt(value: object, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def format_markdown(rows: list[dict], sequence: str, align: str) -> str:
    """The ablation table in Markdown."""
    lines = [
        f"# Ablation on `{sequence}`",
        "",
        f"ATE after {align} alignment. Inlier ratio: two-view RANSAC, mean over frame pairs.",
        "",
        "Used obs moving: share of the observations the estimator used that actually move; static-movable used:"
        " share of corners on parked cars and standing people whose track it used (both need `moving_now` labels).",
        "",
        "| variant | ATE RMSE [m] | final drift [m] | RANSAC inliers | corners kept | dropped moving / unstable"
        " | tracks a frame | used obs moving | static-movable used | real-time factor | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        dropped = r["corners_dropped"] or {}
        lines.append(
            f"| {r['variant']} | {_fmt(r['ate_rmse_m'], '.3f')} | {_fmt(r['final_drift_m'], '.3f')} "
            f"| {_fmt(r['ransac_inlier_ratio'], '.1%')} | {_fmt(r['corners_kept'], 'd')} "
            f"| {dropped.get('moving', 0)} / {dropped.get('unstable', 0)} | {_fmt(r.get('tracks_per_frame'), '.0f')} "
            f"| {_fmt(r.get('used_moving_now'), '.1%')} | {_fmt(r.get('static_movable_used'), '.1%')} "
            f"| {_fmt(r['realtime_factor'], '.2f')} "
            f"| {r['status']}{'' if r['eval_error'] is None else ' (' + r['eval_error'] + ')'} |"
        )
    return "\n".join(lines) + "\n"


def plot_ablation(comparisons: dict[str, Comparison], path: Path) -> Path:
    """Top view of the ground truth and every variant's aligned trajectory."""
    from mdvio.eval.plots import finish_top_view, plt

    fig, ax = plt.subplots(figsize=(7, 6))
    first = next(iter(comparisons.values()))
    ax.plot(first.gt_full.p[:, 0], first.gt_full.p[:, 1], "k--", lw=1.5, label="ground truth")
    for name, cmp in comparisons.items():
        ax.plot(
            cmp.est_aligned.p[:, 0],
            cmp.est_aligned.p[:, 1],
            lw=1.2,
            label=f"{name} (ATE {cmp.summary['ate']['rmse']:.3f} m)",
        )
    return finish_top_view(fig, ax, path, "Ablation: aligned trajectories")
