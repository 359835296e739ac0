"""Tolerant parsing of EuRoC/ASL `data.csv` files: integer-ns timestamps, dropped rows counted by kind.

Real logs hold malformed rows, NaN samples and repeated or backwards timestamps. Each is dropped here and counted
in a `collections.Counter` under `"<sensor>.<kind>"`, so the reader can report what it repaired.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from mdvio.text_files import read_text


def count(warnings: Counter, key: str, n: int) -> None:
    """Add `n` to `warnings[key]`, leaving the Counter free of zero entries."""
    if n:
        warnings[key] += int(n)


_INT64_MIN, _INT64_MAX = int(np.iinfo(np.int64).min), int(np.iinfo(np.int64).max)


def fits_int64(stamp: int) -> bool:
    """Whether an integer-ns stamp fits the int64 every stream is stored in (a longer one is a malformed row)."""
    return _INT64_MIN <= stamp <= _INT64_MAX


def read_rows(path: Path, n_values: int, sensor: str, warnings: Counter) -> tuple[np.ndarray, list[list[str]]]:
    """Rows of a comma-separated file with an integer-ns timestamp first and at least `n_values` more fields.

    Returns `t_ns (N,)` int64 and the remaining fields as strings; comment (`#`) and blank lines are skipped,
    rows with a bad timestamp or too few fields are dropped and counted as `"<sensor>.malformed_row"`.
    """
    lines = read_text(path).splitlines()
    t_ns, fields = [], []
    for line in lines:
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.split(",")]
        try:
            stamp = int(parts[0])
        except ValueError:
            stamp = None
        if stamp is None or not fits_int64(stamp) or len(parts) < n_values + 1:
            warnings[f"{sensor}.malformed_row"] += 1
            continue
        t_ns.append(stamp)
        fields.append(parts[1 : n_values + 1])
    return np.asarray(t_ns, dtype=np.int64), fields


def parse_numbers(t_ns: np.ndarray, fields: list[list[str]], n_values: int, sensor: str, warnings: Counter) -> tuple:
    """`(t_ns (N,), values (N, n_values))` float64, dropping rows whose fields are not numbers
    (`"<sensor>.malformed_row"`) or not finite (`"<sensor>.nan_row"`)."""
    keep: list[int] = []
    rows: list[list[float]] = []
    for i, row in enumerate(fields):
        try:
            rows.append([float(v) for v in row])
            keep.append(i)
        except ValueError:
            warnings[f"{sensor}.malformed_row"] += 1
    values = np.asarray(rows, dtype=float).reshape(-1, n_values)
    return drop_nonfinite(t_ns[np.asarray(keep, dtype=int)], values, sensor, warnings)


def drop_nonfinite(t_ns: np.ndarray, values: np.ndarray, sensor: str, warnings: Counter) -> tuple:
    """`(t_ns, values)` without the rows holding NaN or inf, counted as `"<sensor>.nan_row"`."""
    finite = np.all(np.isfinite(values), axis=1)
    count(warnings, f"{sensor}.nan_row", (~finite).sum())
    return t_ns[finite], values[finite]


# A stream with more than this share of its rows out of order was written in another order (sorted back); below
# it, the backwards rows are glitches (dropped: their stamps cannot be trusted).
SORT_IF_UNORDERED_SHARE = 0.1


def order_rows(t_ns: np.ndarray, sensor: str, warnings: Counter) -> np.ndarray:
    """Indices of the rows to keep, in time order, with strictly increasing stamps.

    A stream mostly out of order (a CSV written backwards, shuffled rows) is sorted (`"<sensor>.sorted_rows"`);
    in an ordered one a row earlier than the latest kept went backwards and is dropped
    (`"<sensor>.backwards_timestamp"`). Of repeated stamps the first row is kept (`"<sensor>.duplicate_timestamp"`).
    """
    if len(t_ns) == 0:
        return np.zeros(0, dtype=int)
    latest_before = np.concatenate([[np.iinfo(np.int64).min], np.maximum.accumulate(t_ns)[:-1]])
    backwards = t_ns < latest_before
    if backwards.sum() > SORT_IF_UNORDERED_SHARE * len(t_ns):
        count(warnings, f"{sensor}.sorted_rows", backwards.sum())
        order = np.argsort(t_ns, kind="stable")
        repeat = np.concatenate([[False], np.diff(t_ns[order]) == 0])
        count(warnings, f"{sensor}.duplicate_timestamp", repeat.sum())
        return order[~repeat]
    duplicate = t_ns == latest_before
    count(warnings, f"{sensor}.duplicate_timestamp", duplicate.sum())
    count(warnings, f"{sensor}.backwards_timestamp", backwards.sum())
    return np.flatnonzero(~(duplicate | backwards))
