"""What a run leaves on disk: `trajectory.txt` written pose by pose, `trajectory_smoothed.txt` keyframe by keyframe
as each leaves the sliding window, and a `report.json` that is valid at any stop.

Ctrl-C, SIGTERM and crashes all end in the same `finally`: the poses already written stay, and the report says
how the run ended (`status`: ok, failed or diverged (`EstimateFailedError`, with its `failure_reason`), interrupted
or crashed: ...). A file that cannot be written (full disk, read-only) is an `OutputError` naming it; a report that
cannot be finished is removed rather than left saying "running".
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

from mdvio.errors import EstimateFailedError, OutputError
from mdvio.eval.trajectory_io import TumWriter
from mdvio.json_record import to_json
from mdvio.types import StateEstimate
from mdvio.vio.interrupts import raise_interrupt
from mdvio.vio.report.run_report import RunReport


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON through a temporary file and a rename, so a reader never sees half a report; OutputError (and no
    temporary file left) when it cannot be written."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(json.dumps(to_json(data), indent=2) + "\n")
        os.replace(tmp, path)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write ({err.strerror})") from None


class RunOutput:
    """Context manager owning `out_dir/trajectory.txt`, `out_dir/trajectory_smoothed.txt` and `out_dir/report.json`
    for one run.

    `report` is the run's report, which the pipeline fills; `save()` may be called at any time (e.g. every few
    seconds) and is called on exit whatever the cause, with `status` and `wall_s` set.
    """

    def __init__(self, out_dir: str | Path, report: RunReport) -> None:
        self.out_dir = Path(out_dir)
        self.report = report
        self.writer = TumWriter(self.out_dir / "trajectory.txt")
        self.smoothed_writer = TumWriter(self.out_dir / "trajectory_smoothed.txt")
        self._tic = 0.0
        self._cpu_tic = 0.0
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
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self.writer.__enter__()
            self.smoothed_writer.__enter__()
        except OSError as err:
            raise OutputError(f"{err.filename or self.out_dir}: cannot write ({err.strerror})") from None
        self._tic = time.perf_counter()
        self._cpu_tic = time.process_time()
        self.report.status = "running"
        self._old_sigterm = signal.signal(signal.SIGTERM, raise_interrupt)
        try:
            self.save()
        except BaseException:
            self._close_writers()
            signal.signal(signal.SIGTERM, self._old_sigterm or signal.SIG_DFL)
            raise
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

    def cpu_s(self) -> float:
        """CPU time of this process (every thread) since the run started, s."""
        return time.process_time() - self._cpu_tic

    def save(self) -> None:
        """Write the report as it stands now."""
        self.report.poses_written = self.writer.count
        self.report.smoothed_poses_written = self.smoothed_writer.count
        self.report.wall_s = round(self.elapsed_s(), 3)
        write_json_atomic(self.report_path, to_json(self.report))

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: object) -> None:
        if exc_type is None:
            self.report.status = "ok"
        elif isinstance(exc, EstimateFailedError):
            self.report.status = exc.status
            self.report.failure_reason = exc.reason
        elif issubclass(exc_type, KeyboardInterrupt):
            self.report.status = "interrupted"
        else:
            self.report.status = f"crashed: {exc_type.__name__}: {exc}"
        signal.signal(signal.SIGTERM, self._old_sigterm or signal.SIG_DFL)
        try:
            self._close_writers()
            self.save()
        except (OSError, OutputError):
            with contextlib.suppress(OSError):  # a report that says "running" after the run ended would lie
                self.report_path.unlink(missing_ok=True)
            if exc_type is None or not issubclass(exc_type, OutputError):
                raise

    def _close_writers(self) -> None:
        try:
            self.writer.close()
            self.smoothed_writer.close()
        except OSError as err:
            raise OutputError(f"{self.out_dir}: cannot write the trajectory ({err.strerror})") from None
