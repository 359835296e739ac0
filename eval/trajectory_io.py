"""All trajectory file formats in one place: TUM, EuRoC/ASL CSV, KITTI (+ times file), RTK CSV; TUM writer.

Formats are detected by content (header and column count) and can be forced. Quaternion order is converted
here and nowhere else: TUM `qx qy qz qw`, EuRoC `qw qx qy qz`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.errors import OutputError
from mdvio.eval.errors import TrajectoryFileError
from mdvio.eval.geodesy import geodetic_to_enu
from mdvio.eval.trajectory import Trajectory
from mdvio.text_files import read_text

FORMATS = ("auto", "tum", "euroc", "kitti", "rtk")
_SPLIT = re.compile(r"[,\s]+")
_NS_STEP_THRESHOLD = 1e3  # a median time step this large can only be nanoseconds


@dataclass
class _Table:
    """Numeric rows of a text file with their 1-based line numbers, and the header line if any."""

    path: Path
    header: str
    rows: np.ndarray  # (N, C)
    line_numbers: list[int]
    comma: bool


def _read_table(path: Path) -> _Table:
    if not path.is_file():
        raise TrajectoryFileError(f"{path}: no such file")
    header, comma = "", False
    rows: list[list[float]] = []
    numbers: list[int] = []
    ncols: int | None = None
    text = read_text(path, error=TrajectoryFileError)
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#") or (not rows and re.match(r"^[A-Za-z_\"]", line)):
            header = header or line.lstrip("#").strip()
            continue
        tokens = [t for t in _SPLIT.split(line) if t]
        if ncols is None:
            ncols, comma = len(tokens), "," in line
        elif len(tokens) != ncols:
            raise TrajectoryFileError(f"{path}:{lineno}: {len(tokens)} columns, expected {ncols}")
        try:
            rows.append([float(t) for t in tokens])
        except ValueError:
            raise TrajectoryFileError(f"{path}:{lineno}: not a number in {line[:60]!r}") from None
        numbers.append(lineno)
    if not rows:
        raise TrajectoryFileError(f"{path}: no poses in file")
    table = np.asarray(rows, dtype=float)
    bad = ~np.isfinite(table).all(axis=1)
    if bad.any():
        raise TrajectoryFileError(f"{path}:{numbers[int(np.argmax(bad))]}: NaN or infinite value")
    return _Table(path, header, table, numbers, comma)


def _header_fields(header: str) -> list[str]:
    return [re.sub(r"\[.*?\]", "", f).strip().lower() for f in re.split(r"[,\s]+", header) if f]


def detect_format(table: _Table) -> str:
    """The format of a parsed file: `tum`, `euroc`, `kitti` or `rtk`."""
    fields = _header_fields(table.header)
    ncols = table.rows.shape[1]
    if any(f.startswith("lat") for f in fields) or (ncols == 4 and {"x", "y", "z"} <= set(fields)):
        return "rtk"
    if ncols == 12:
        return "kitti"
    if ncols >= 8 and (table.comma or ncols > 8):
        return "euroc"
    if ncols == 8:
        return "tum"
    raise TrajectoryFileError(
        f"{table.path}: cannot tell the format from {ncols} columns; pass it explicitly (tum|euroc|kitti|rtk)"
    )


def _to_seconds(t: np.ndarray, time_unit: str) -> np.ndarray:
    if time_unit == "ns":
        return t * 1e-9
    if time_unit == "s":
        return t
    steps = np.diff(t)
    is_ns = np.abs(t).max() > 1e11 or (len(steps) and np.median(np.abs(steps)) > _NS_STEP_THRESHOLD)
    return t * 1e-9 if is_ns else t


def _check_monotonic(table: _Table, t_s: np.ndarray) -> None:
    step = np.diff(t_s)
    if (step <= 0).any():
        i = int(np.argmax(step <= 0)) + 1
        raise TrajectoryFileError(f"{table.path}:{table.line_numbers[i]}: timestamps not strictly increasing")


def _rotations(table: _Table, quat_xyzw: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(quat_xyzw, axis=1)
    if (norms < 1e-6).any():
        raise TrajectoryFileError(f"{table.path}:{table.line_numbers[int(np.argmax(norms < 1e-6))]}: zero quaternion")
    return rotations_from_quat(quat_xyzw / norms[:, None], "xyzw")


def _column(fields: list[str], names: tuple[str, ...], table: _Table) -> int:
    for i, f in enumerate(fields):
        if any(f == n or f.startswith(n) for n in names):
            return i
    raise TrajectoryFileError(f"{table.path}: header has no column {names[0]!r} (header: {table.header!r})")


def _parse_rtk(table: _Table, time_unit: str) -> Trajectory:
    fields = _header_fields(table.header)
    if len(fields) != table.rows.shape[1]:
        raise TrajectoryFileError(f"{table.path}: header names {len(fields)} columns, rows have {table.rows.shape[1]}")
    t = table.rows[:, _column(fields, ("timestamp", "time", "t", "stamp"), table)]
    if any(f.startswith("lat") for f in fields):
        lat = table.rows[:, _column(fields, ("lat",), table)]
        lon = table.rows[:, _column(fields, ("lon", "lng"), table)]
        alt = table.rows[:, _column(fields, ("alt", "height", "h"), table)]
        if (np.abs(lat) > 90).any() or (np.abs(lon) > 180).any():
            raise TrajectoryFileError(f"{table.path}: latitude/longitude out of range (degrees expected)")
        p = geodetic_to_enu(lat, lon, alt, origin=(lat[0], lon[0], alt[0]))
    else:
        p = table.rows[:, [_column(fields, (c,), table) for c in ("x", "y", "z")]]
    return Trajectory(_to_seconds(t, time_unit), p, None)


def _parse_kitti(table: _Table, times_path: Path | None) -> Trajectory:
    if times_path is None:
        raise TrajectoryFileError(f"{table.path}: KITTI poses have no timestamps; pass a times file")
    times = _read_table(Path(times_path)).rows
    if times.shape[1] != 1 or len(times) != len(table.rows):
        raise TrajectoryFileError(f"{times_path}: expected {len(table.rows)} times, one per line")
    T = table.rows.reshape(-1, 3, 4)
    return Trajectory(times[:, 0], T[:, :, 3], T[:, :, :3])


def read_trajectory(
    path: str | Path, fmt: str = "auto", times_path: str | Path | None = None, time_unit: str = "auto"
) -> Trajectory:
    """Read a trajectory file; `fmt` is one of FORMATS, `time_unit` is `auto`, `s` or `ns`.

    Raises TrajectoryFileError (one line, naming the file and line) on any malformed input.
    """
    table = _read_table(Path(path))
    fmt = detect_format(table) if fmt == "auto" else fmt
    rows = table.rows
    if fmt == "tum":
        if rows.shape[1] != 8:
            raise TrajectoryFileError(f"{path}: TUM needs 8 columns (t x y z qx qy qz qw), found {rows.shape[1]}")
        traj = Trajectory(_to_seconds(rows[:, 0], time_unit), rows[:, 1:4], _rotations(table, rows[:, 4:8]))
    elif fmt == "euroc":
        if rows.shape[1] < 8:
            raise TrajectoryFileError(f"{path}: EuRoC needs >= 8 columns (ns, p xyz, q wxyz), found {rows.shape[1]}")
        quat_xyzw = rows[:, [5, 6, 7, 4]]
        unit = "ns" if time_unit == "auto" else time_unit
        traj = Trajectory(_to_seconds(rows[:, 0], unit), rows[:, 1:4], _rotations(table, quat_xyzw))
    elif fmt == "kitti":
        traj = _parse_kitti(table, Path(times_path) if times_path else None)
    elif fmt == "rtk":
        traj = _parse_rtk(table, time_unit)
    else:
        raise TrajectoryFileError(f"{path}: unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    _check_monotonic(table, traj.t_s)
    return traj


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    """`(N, 3, 3)` rotations -> `(N, 4)` Hamilton quaternions w-first, with w >= 0 so the output is unique."""
    q = Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]
    return np.where(q[:, :1] < 0, -q, q)


def rotations_from_quat(q: np.ndarray, order: str) -> np.ndarray:
    """Unit quaternions `(..., 4)` in `order` "xyzw" (TUM, scipy) or "wxyz" (EuRoC/ASL) -> rotation matrices."""
    q = np.asarray(q, np.float64)
    if order == "wxyz":
        q = q[..., [1, 2, 3, 0]]
    elif order != "xyzw":
        raise ValueError(f"quaternion order {order!r}: xyzw or wxyz")
    return Rotation.from_quat(q).as_matrix()


def write_tum_exact(path: str | Path, t_ns: np.ndarray, T_W_B: np.ndarray) -> None:
    """A TUM trajectory whose seconds are written exactly from integer nanoseconds and whose values round-trip
    (`repr`): ground truth written by `vio synth`. Runs stream theirs through `TumWriter`."""
    q = quat_wxyz(T_W_B[:, :3, :3])
    values = np.hstack([T_W_B[:, :3, 3], q[:, [1, 2, 3, 0]]])
    lines = [
        f"{int(t) // 10**9}.{int(t) % 10**9:09d} " + " ".join(repr(float(x)) for x in row) + "\n"
        for t, row in zip(t_ns, values, strict=True)
    ]
    Path(path).write_text(TumWriter.HEADER + "".join(lines))


def _tum_line(t_s: float, T_W_B: np.ndarray) -> str:
    qx, qy, qz, qw = Rotation.from_matrix(T_W_B[:3, :3]).as_quat()
    x, y, z = T_W_B[:3, 3]
    return f"{t_s:.9f} {x:.9f} {y:.9f} {z:.9f} {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}\n"


def write_tum(path: str | Path, t_s: np.ndarray, T_W_B: np.ndarray) -> None:
    """Write poses `T_W_B (N, 4, 4)` at times `t_s (N,)` as a TUM trajectory."""
    with TumWriter(path) as writer:
        for t, T in zip(t_s, np.asarray(T_W_B).reshape(-1, 4, 4), strict=True):
            writer.write(float(t), T)


class TumWriter:
    """Appends TUM lines one pose at a time, flushing each, so an interrupted run keeps every pose written."""

    HEADER = "# timestamp tx ty tz qx qy qz qw\n"

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: TextIO | None = None
        self.count = 0

    def __enter__(self) -> TumWriter:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("w")
            self._file.write(self.HEADER)
            self._file.flush()
        except OSError as err:
            raise OutputError(f"{self.path}: cannot write ({err.strerror})") from None
        return self

    def write(self, t_s: float, T_W_B: np.ndarray) -> None:
        """Append the pose `T_W_B` (4x4) at time `t_s` seconds."""
        if self._file is None:
            self.__enter__()
        assert self._file is not None  # opened by __enter__
        try:
            self._file.write(_tum_line(t_s, np.asarray(T_W_B, dtype=float)))
            self._file.flush()
        except OSError as err:
            raise OutputError(f"{self.path}: cannot write ({err.strerror})") from None
        self.count += 1

    def close(self) -> None:
        """Close the file (poses already written stay on disk) and count its poses again.

        An interrupt (Ctrl-C, SIGTERM) can land between a line's write and `count += 1`; recounting the closed
        file keeps `count` (the report's `poses_written`) equal to what is on disk.
        """
        if self._file is not None:
            file, self._file = self._file, None
            try:
                file.close()
            except OSError as err:
                raise OutputError(f"{self.path}: cannot write ({err.strerror})") from None
            with self.path.open() as f:
                self.count = sum(1 for line in f if line.strip() and not line.startswith("#"))

    def __exit__(self, *exc: object) -> None:
        self.close()
