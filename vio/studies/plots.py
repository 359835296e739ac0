"""A batch's plots: ATE per sequence per variant (grouped bars) and every sequence's trajectories on a grid."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

from mdvio.datasets.euroc.groundtruth import read_groundtruth
from mdvio.eval.errors import MdvioError
from mdvio.eval.evaluate import compare
from mdvio.eval.plots import plt
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import read_trajectory


def _ordered(values: list[str]) -> list[str]:
    return list(dict.fromkeys(values))


def plot_ate(rows: list[dict], path: Path) -> Path:
    """Grouped bars: ATE RMSE (se3) of each sequence, one bar per variant; a pair without a value has no bar."""
    sequences = _ordered([r["sequence"] for r in rows])
    variants = _ordered([r["variant"] for r in rows])
    cell = {(r["sequence"], r["variant"]): r["ate_rmse_m"] for r in rows}
    width = 0.8 / max(1, len(variants))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(sequences) * max(1, len(variants)) ** 0.5), 4.5))
    for k, variant in enumerate(variants):
        xs = [i + (k - (len(variants) - 1) / 2) * width for i in range(len(sequences))]
        bars = [(x, h) for x, s in zip(xs, sequences, strict=True) if (h := cell.get((s, variant))) is not None]
        ax.bar([x for x, _ in bars], [h for _, h in bars], width, label=variant)
    ax.set_xticks(range(len(sequences)), sequences, rotation=30, ha="right", fontsize=8)
    ax.set(ylabel="ATE RMSE [m] (se3)", title="ATE per sequence and variant")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _groundtruth(sequence_path: Path) -> Trajectory | None:
    """The sequence's own ground truth, read quietly; None for a track file or one without (or out of reach)."""
    mav0 = sequence_path / "mav0"
    if not mav0.is_dir():
        return None
    try:
        truth = read_groundtruth(mav0, Counter())
    except (MdvioError, OSError):
        return None
    return None if truth is None else Trajectory.from_T(truth.t_ns * 1e-9, truth.T_W_B)


def plot_trajectory_grid(rows: list[dict], out_dir: Path, path: Path) -> Path:
    """One top view per sequence: its ground truth and each variant's trajectory, se3-aligned when it can be."""
    sequences = _ordered([r["sequence"] for r in rows])
    cols = min(3, len(sequences))
    nrows = math.ceil(len(sequences) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.5 * cols, 4.0 * nrows), squeeze=False)
    for ax, seq in zip(axes.flat, sequences, strict=False):  # the grid may have spare cells
        seq_rows = [r for r in rows if r["sequence"] == seq]
        gt = _groundtruth(Path(seq_rows[0]["path"]))
        if gt is not None:
            ax.plot(gt.p[:, 0], gt.p[:, 1], "k--", lw=1.2, label="ground truth")
        for row in seq_rows:
            p = _positions(out_dir / row["run_dir"] / "trajectory.txt", gt) if row["status"] == "ok" else None
            if p is not None:
                ax.plot(p[:, 0], p[:, 1], lw=1.0, label=row["variant"])
        ax.set_title(seq, fontsize=9)
        ax.axis("equal")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a sequence with no trajectory at all has nothing to label
            ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(sequences) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _positions(trajectory: Path, gt: Trajectory | None):
    try:
        est = read_trajectory(trajectory, "tum")
        return est.p if gt is None else compare(gt, est, "se3", max_dt=0.005).est_aligned.p
    except MdvioError:
        return None
