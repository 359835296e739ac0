"""A batch's results as files: `results.csv` and `results.json` (one row per pair, then each variant's mean and
median) and `results.md` (sequence x variant tables of each metric, with mean and median rows)."""

from __future__ import annotations

import csv
import statistics
from pathlib import Path

from mdvio.vio.report.output import write_json_atomic

# metric key, its heading, its format in the Markdown tables
METRICS = (
    ("ate_rmse_m", "ATE RMSE [m] (se3)", ".4f"),
    ("final_drift_m", "final drift [m] (se3)", ".4f"),
    ("realtime_factor", "real-time factor", ".2f"),
    ("resets", "resets", "d"),
)
COLUMNS = (
    "sequence",
    "variant",
    "status",
    "ate_rmse_m",
    "ate_posyaw_m",
    "final_drift_m",
    "realtime_factor",
    "resets",
    "poses",
    "frames",
    "wall_s",
    "error",
    "note",
    "run_dir",
    "path",
)
_SUMMARY_METRICS = ("ate_rmse_m", "ate_posyaw_m", "final_drift_m", "realtime_factor", "resets")


def _ordered(values: list[str]) -> list[str]:
    return list(dict.fromkeys(values))


def summary(rows: list[dict]) -> dict[str, dict[str, dict]]:
    """Per variant and metric: mean, median and how many pairs had a value (failed pairs have none)."""
    out: dict[str, dict[str, dict]] = {}
    for variant in _ordered([r["variant"] for r in rows]):
        out[variant] = {}
        for key in _SUMMARY_METRICS:
            values = [r[key] for r in rows if r["variant"] == variant and r[key] is not None]
            out[variant][key] = {
                "mean": statistics.fmean(values) if values else None,
                "median": statistics.median(values) if values else None,
                "n": len(values),
            }
    return out


def _summary_rows(stats: dict[str, dict[str, dict]]) -> list[dict]:
    rows = []
    for which in ("mean", "median"):
        for variant, metrics in stats.items():
            row: dict = dict.fromkeys(COLUMNS)
            row.update(sequence=which, variant=variant)
            row.update({key: metrics[key][which] for key in _SUMMARY_METRICS})
            rows.append(row)
    return rows


def write_results(rows: list[dict], out_dir: Path, header: dict) -> list[Path]:
    """Write results.csv, results.md and results.json into `out_dir`; `header` goes into the JSON as is."""
    out_dir = Path(out_dir)
    rows = [_relative(r, out_dir) for r in rows]
    stats = summary(rows)
    csv_path, md_path, json_path = out_dir / "results.csv", out_dir / "results.md", out_dir / "results.json"
    tmp = csv_path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows + _summary_rows(stats))
    tmp.replace(csv_path)
    tmp = md_path.with_suffix(".md.tmp")
    tmp.write_text(format_markdown(rows, stats, header.get("title", "Batch results")))
    tmp.replace(md_path)
    write_json_atomic(json_path, header | {"rows": rows, "summary": stats})
    return [csv_path, md_path, json_path]


def _relative(row: dict, out_dir: Path) -> dict:
    run_dir = Path(row["run_dir"])
    if run_dir.is_absolute() and run_dir.is_relative_to(out_dir.absolute()):
        return row | {"run_dir": run_dir.relative_to(out_dir.absolute()).as_posix()}
    return row


def _fmt(value: object, spec: str) -> str:
    if value is None:
        return "–"
    if spec == "d" and isinstance(value, float):
        spec = ".1f"  # a mean of counts
    return format(value, spec)


def _status_cell(row: dict) -> str:
    if row["status"] == "ok":
        return "ok" + (f" ({row['note']})" if row["note"] else "")
    return f"{row['status']}: {row['error']}" if row["error"] else str(row["status"])


def format_markdown(rows: list[dict], stats: dict[str, dict[str, dict]], title: str) -> str:
    """Each metric as a sequence x variant table with mean and median rows, then the status of every pair."""
    sequences = _ordered([r["sequence"] for r in rows])
    variants = _ordered([r["variant"] for r in rows])
    cell = {(r["sequence"], r["variant"]): r for r in rows}
    head = "| sequence | " + " | ".join(variants) + " |"
    rule = "|---" * (len(variants) + 1) + "|"
    done = sum(r["status"] == "ok" for r in rows)
    lines = [f"# {title}", "", f"{done} of {len(rows)} pairs finished ok.", ""]
    for key, heading, spec in METRICS:
        lines += [f"## {heading}", "", head, rule]
        for seq in sequences:
            values = [_fmt(cell[(seq, v)][key] if (seq, v) in cell else None, spec) for v in variants]
            lines.append(f"| {seq} | " + " | ".join(values) + " |")
        for which in ("mean", "median"):
            values = [_fmt(stats[v][key][which], spec) for v in variants]
            lines.append(f"| **{which}** | " + " | ".join(values) + " |")
        lines.append("")
    lines += ["## status", "", head, rule]
    for seq in sequences:
        values = [_status_cell(cell[(seq, v)]) if (seq, v) in cell else "–" for v in variants]
        lines.append(f"| {seq} | " + " | ".join(v.replace("|", "/") for v in values) + " |")
    return "\n".join(lines) + "\n"
