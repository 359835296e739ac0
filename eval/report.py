"""Human-readable text of an evaluation summary (the table `vio eval` prints)."""

from __future__ import annotations

import math

_STATS = ("rmse", "mean", "median", "std", "min", "max")


def _row(name: str, stats: dict | None, unit: str) -> str:
    if stats is None:
        return f"{name:<22}" + "n/a (no orientation)".rjust(10)
    return f"{name:<22}" + "".join(f"{stats[k]:>10.4f}" for k in _STATS) + f"  {unit}"


def format_table(summary: dict) -> str:
    """A fixed-width table of ATE / RPE statistics followed by scale, path length and final drift."""
    rpe = summary["rpe"]
    unit = "frames" if rpe["unit"] == "frames" else "m"
    lines = [
        f"pairs: {summary['pairs']}   align: {summary['align']} (on {summary['n_align']} pairs)   "
        f"scale: {summary['scale']:.6f}   duration: {summary['duration_s']:.2f} s",
        f"{'':<22}" + "".join(f"{k:>10}" for k in _STATS),
        _row("ATE trans", summary["ate"], "m"),
        _row("ATE rot", summary["ate_rot_deg"], "deg"),
        _row(f"RPE trans ({rpe['delta']:g} {unit})", rpe["trans_m"], "m"),
        _row(f"RPE rot ({rpe['delta']:g} {unit})", rpe["rot_deg"], "deg"),
        f"path length: {summary['path_length_m']:.3f} m   final drift: {summary['final_drift_m']:.4f} m"
        + (f" ({summary['final_drift_percent']:.3f} % of path)" if summary["final_drift_percent"] is not None else ""),
    ]
    return "\n".join(lines)


def json_safe(value: object) -> object:
    """`value` with every non-finite float (NaN, inf) as None, so `json.dumps(..., allow_nan=False)` gives
    standard JSON (`NaN` is not JSON: other tools' parsers reject the file)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value
