"""PNG plots of an evaluation: top view of both trajectories (estimate coloured by error), error over time."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: works on machines without a display
import matplotlib.pyplot as plt  # noqa: E402

from mdvio.eval.evaluate import Comparison  # noqa: E402
from mdvio.eval.trajectory import Trajectory  # noqa: E402


def finish_top_view(fig: plt.Figure, ax: plt.Axes, path: Path, title: str) -> Path:
    """Metric equal-aspect x-y axes, grid and legend; save to `path` and close the figure."""
    ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
    ax.axis("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_top_view(cmp: Comparison, path: Path, title: str = "") -> Path:
    """Ground truth and aligned estimate in the x-y plane, the estimate coloured by its ATE (m)."""
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(cmp.gt_full.p[:, 0], cmp.gt_full.p[:, 1], "k--", lw=1.2, label="ground truth")
    sc = ax.scatter(
        cmp.est_aligned.p[:, 0],
        cmp.est_aligned.p[:, 1],
        c=cmp.ate_m,
        s=8,
        cmap="viridis",
        label=f"estimate ({cmp.summary['align']} aligned)",
    )
    fig.colorbar(sc, ax=ax, label="ATE [m]")
    ax.plot(*cmp.gt.p[0, :2], "go", label="start")
    return finish_top_view(fig, ax, path, title or f"ATE RMSE {cmp.summary['ate']['rmse']:.4f} m")


def plot_error_over_time(cmp: Comparison, path: Path) -> Path:
    """ATE (m) against time since the first pair."""
    t = cmp.gt.t_s - cmp.gt.t_s[0]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, cmp.ate_m, lw=1.2)
    ax.axhline(cmp.summary["ate"]["rmse"], color="r", ls="--", lw=1, label="rmse")
    ax.set(xlabel="time [s]", ylabel="ATE [m]", title="Absolute trajectory error over time")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(cmp: Comparison, out_dir: Path) -> list[Path]:
    """Both plots into `out_dir` (`trajectory_top.png`, `ate_over_time.png`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    top = plot_top_view(cmp, out_dir / "trajectory_top.png")
    return [top, plot_error_over_time(cmp, out_dir / "ate_over_time.png")]


def plot_trajectory(traj: Trajectory, path: Path) -> Path:
    """Top view of one trajectory (no ground truth to compare with)."""
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(traj.p[:, 0], traj.p[:, 1], lw=1.2, label="estimate")
    ax.plot(*traj.p[0, :2], "go", label="start")
    return finish_top_view(fig, ax, path, "Estimated trajectory (top view)")
