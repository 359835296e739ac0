"""What a run leaves on disk: `trajectory.txt` written pose by pose, `trajectory_smoothed.txt` keyframe by keyframe
as each leaves the sliding window, and a `report.json` that is valid at any stop.

Ctrl-C, SIGTERM and crashes all end in the same `finally`: the poses already written stay, and the report says
how the run ended (`status`: ok, interrupted or crashed: ...).
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from mdvio.eval.trajectory_io import TumWriter
from mdvio.types import StateEstimate
from mdvio.vio.interrupts import raise_interrupt


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON through a temporary file and a rename, so a reader never sees half a report."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=_json_default) + "\n")
    os.replace(tmp, path)


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


class RunOutput:
    """Context manager owning `out_dir/trajectory.txt`, `out_dir/trajectory_smoothed.txt` and `out_dir/report.json`
    for one run.

    `report` is a dict the pipeline fills; `save()` may be called at any time (e.g. every few seconds) and is
    called on exit whatever the cause, with `status` and `wall_s` set.
    """

    def __init__(self, out_dir: str | Path, report: dict | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.report: dict = dict(report or {})
        self.writer = TumWriter(self.out_dir / "trajectory.txt")
        self.smoothed_writer = TumWriter(self.out_dir / "trajectory_smoothed.txt")
        self._tic = 0.0
        self._old_sigterm: Callable[[int, FrameType | None], Any] | int | None = None

    @property
    def trajectory_path(self) -> Path:
        """The TUM trajectory file."""
        return self.writer.path

    @property
    def report_path(self) -> Path:
        """The report file."""
        return self.out_dir / "report.json"

    def __enter__(self) -> RunOutput:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.writer.__enter__()
        self.smoothed_writer.__enter__()
        self._tic = time.perf_counter()
        self.report["status"] = "running"
        self._old_sigterm = signal.signal(signal.SIGTERM, raise_interrupt)
        self.save()
        return self

    def write(self, state: StateEstimate) -> None:
        """Append one pose `T_W_B` at the state's time."""
        self.writer.write(state.t_ns * 1e-9, state.T_W_B)

    def write_smoothed(self, states: list[StateEstimate]) -> None:
        """Append keyframes' smoothed poses (`VioEstimator.pop_smoothed`)."""
        for state in states:
            self.smoothed_writer.write(state.t_ns * 1e-9, state.T_W_B)

    def elapsed_s(self) -> float:
        """Wall time since the run started, s."""
        return time.perf_counter() - self._tic

    def save(self) -> None:
        """Write the report as it stands now."""
        self.report["poses_written"] = self.writer.count
        self.report["smoothed_poses_written"] = self.smoothed_writer.count
        self.report["wall_s"] = round(self.elapsed_s(), 3)
        write_json_atomic(self.report_path, self.report)

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: object) -> None:
        if exc_type is None:
            self.report["status"] = "ok"
        elif issubclass(exc_type, KeyboardInterrupt):
            self.report["status"] = "interrupted"
        else:
            self.report["status"] = f"crashed: {exc_type.__name__}: {exc}"
        signal.signal(signal.SIGTERM, self._old_sigterm or signal.SIG_DFL)
        self.writer.close()
        self.smoothed_writer.close()
        self.save()
