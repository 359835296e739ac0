"""The backend a few frames behind the frontend, in its own process: the frontend of frame i overlaps the
backend of frames i-1, i-2, ...

GTSAM's Python calls hold the GIL, so a backend thread slows the frontend down instead of overlapping it (the
real-time factor of `bench/bench_pipeline.py` shows it); a child process gets the second core for itself. Inline, the
same frames are estimated in the same order, so a run gives the same trajectory either way (the caller makes what
the frontend sees of the backend independent of timing): the process changes the wall time, never the numbers.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import logging
import multiprocessing
import os
import signal
import sys
import time
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import NamedTuple, cast

import numpy as np

from mdvio.backend.config import BackendConfig
from mdvio.backend.estimator import VioEstimator
from mdvio.backend.report import BackendReport, BackendUnavailable
from mdvio.calib.imu_noise import ImuNoise
from mdvio.errors import MdvioError
from mdvio.types import FrameObservations, ImuBatch, StateEstimate
from mdvio.vio.interrupts import interrupts_deferred

log = logging.getLogger(__name__)
_ALIVE_CHECK_S = 1.0  # while waiting for the child, check this often that it still lives, s
# A frame costs the backend well under 2 s: a child that is alive and silent this long has hung.
REPLY_TIMEOUT_S = 120.0


class BackendResult(NamedTuple):
    """What the backend made of one frame."""

    states: list[StateEstimate]  # the frame's states (none before initialization)
    backend_ms: float  # its backend time
    smoothed: list[StateEstimate]  # the keyframes' smoothed states it made final
    admitted_ids: np.ndarray  # the frame's tracks the estimator used (with motion evidence: the belief's)
    points_W: np.ndarray | None = None  # (N, 3) the window's points after a keyframe, when asked (a viewer)


# The messages to the child, one class each: an unknown one is an error, never taken for another.
@dataclass(frozen=True)
class FrameRequest:
    """Estimate one frame; answered with its `BackendResult` (with the window's points when `window_points`)."""

    obs: FrameObservations
    window_points: bool = False


@dataclass(frozen=True)
class ReportRequest:
    """The estimator's report; answered with a `BackendReport`."""


@dataclass(frozen=True)
class FinishRequest:
    """The smoothed states of the keyframes still in the window; answered with a list of `StateEstimate`."""


@dataclass(frozen=True)
class StopRequest:
    """End the child; not answered."""


# The child's answers: the value asked for, or what went wrong there.
@dataclass(frozen=True)
class Answer:
    """A request's result."""

    value: object


@dataclass(frozen=True)
class Failure:
    """The exception a request raised in the child, as its type's name and message (raised again here)."""

    kind: str
    message: str


class BackendFailedError(MdvioError):
    """The estimator raised in the child process."""


class BackendUnavailableError(MdvioError):
    """The child is gone, was stopped, or gave no answer in time."""


def _timed(estimator: VioEstimator, obs: FrameObservations, window_points: bool = False) -> BackendResult:
    tic = time.perf_counter()
    states = estimator.add_frame(obs)
    ms = 1e3 * (time.perf_counter() - tic)  # the viewer's points are not the backend's time
    points = estimator.window_points() if window_points and any(s.is_keyframe for s in states) else None
    return BackendResult(states, ms, estimator.pop_smoothed(), estimator.admitted_ids, points)


def _handle(estimator: VioEstimator, request: object) -> object:
    if isinstance(request, FrameRequest):
        return _timed(estimator, request.obs, request.window_points)
    if isinstance(request, FinishRequest):
        return estimator.finish()
    if isinstance(request, ReportRequest):
        return estimator.report()
    raise TypeError(f"unknown request {type(request).__name__}")


_PR_SET_PDEATHSIG = 1  # prctl option: the signal this process gets when its parent dies (Linux)


def _die_with_parent(parent_pid: int) -> None:
    """End this child when the parent dies for any reason (SIGKILL, the OOM killer), not only on a clean stop:
    the kernel sends SIGTERM on the parent's death (Linux), and the pipe's EOF covers the other systems."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
    if os.getppid() != parent_pid:  # the parent died before the request above took effect
        os._exit(0)


def _serve(
    conn: Connection,
    parent_end: Connection | None,
    parent_pid: int,
    T_B_C: np.ndarray,
    focal_px: float,
    noise: ImuNoise,
    config: BackendConfig,
    imu: ImuBatch,
    T_B_C1: np.ndarray | None,
    motion_evidence: bool,
) -> None:
    """The child's loop: each request (`FrameRequest`, `ReportRequest`, `FinishRequest`) answered with an `Answer`
    or a `Failure`, in order, until a `StopRequest` or the parent's end."""
    # Ctrl-C reaches the whole process group: the parent decides when to stop, after collecting the last frame.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler, which raises KeyboardInterrupt
    _die_with_parent(parent_pid)
    if parent_end is not None:  # a forked child holds a copy of the parent's end: while it is open, no EOF comes
        parent_end.close()
    estimator = VioEstimator(T_B_C, focal_px, noise, config, T_B_C1, motion_evidence)
    estimator.add_imu(imu)
    while True:
        try:
            request = conn.recv()
        except EOFError:  # the parent is gone
            return
        if isinstance(request, StopRequest):
            return
        try:
            answer = _handle(estimator, request)
            if isinstance(answer, BackendReport):  # this process is the backend's alone: its CPU time is the backend's
                answer = dataclasses.replace(answer, process_cpu_s=round(time.process_time(), 3))
            conn.send(Answer(answer))
        except Exception as exc:  # noqa: BLE001 (handed to the parent, which raises it)
            conn.send(Failure(type(exc).__name__, str(exc)))


class BackendWorker:
    """Runs `VioEstimator.add_frame` on submitted frames in order; `collect` returns the oldest one's states.

    `separate_process=False` runs the estimator inline, at `collect` (same results, no overlap). `focal_px`: the
    left camera's focal length, px (calibration); `T_B_C1`: the right camera, for stereo observations;
    `motion_evidence`: the estimator's motion belief decides which tracks it uses; `window_points`: each
    keyframe's result carries the window's points (for a viewer; the estimate is the same either way).
    """

    def __init__(
        self,
        T_B_C: np.ndarray,
        focal_px: float,
        noise: ImuNoise,
        config: BackendConfig,
        imu: ImuBatch,
        separate_process: bool = True,
        T_B_C1: np.ndarray | None = None,
        motion_evidence: bool = False,
        window_points: bool = False,
    ) -> None:
        self.window_points = window_points
        self._pending: deque[FrameObservations | None] = deque()  # inline: the frames; process: placeholders
        self._replies: deque[Answer | Failure] = deque()  # read from the pipe, not handed to the caller yet
        self._estimator: VioEstimator | None = None
        self._conn: Connection | None = None
        if separate_process:
            # fork: spawn would re-import the caller's main module (scripts without a __main__ guard break). The
            # child runs only GTSAM and numpy, never torch, whose thread pool is what makes forking unsafe.
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork") if "fork" in methods else multiprocessing.get_context("spawn")
            self._conn, child = ctx.Pipe()
            parent_end = self._conn if ctx.get_start_method() == "fork" else None
            args = (child, parent_end, os.getpid(), T_B_C, focal_px, noise, config, imu, T_B_C1, motion_evidence)
            self._process = ctx.Process(target=_serve, args=args, daemon=True)
            self._process.start()
            child.close()
        else:
            self._estimator = VioEstimator(T_B_C, focal_px, noise, config, T_B_C1, motion_evidence)
            self._estimator.add_imu(imu)

    @property
    def n_pending(self) -> int:
        """Frames submitted and not collected yet."""
        return len(self._pending)

    def submit(self, obs: FrameObservations) -> None:
        """Start (process) or queue (inline) the backend on `obs`."""
        if self._conn is None:
            self._pending.append(obs)
            return
        with interrupts_deferred():  # whole messages only: half of one leaves the child waiting for the rest
            try:
                self._conn.send(FrameRequest(obs, self.window_points))
            except OSError:
                raise BackendUnavailableError(f"backend process ended (exit code {self._process.exitcode})") from None
            self._pending.append(None)

    def collect(self, timeout_s: float = REPLY_TIMEOUT_S) -> BackendResult:
        """The oldest submitted frame's states and time (waits for it, at most `timeout_s` for the child to
        answer); the backend's errors re-raised."""
        if self._estimator is not None:
            obs = self._pending.popleft()  # popped first: never re-run a cut-short frame
            assert obs is not None  # inline, the queue holds the frames themselves
            return _timed(self._estimator, obs, self.window_points)
        if not self._replies:
            try:
                self._wait(timeout_s)  # an interrupt while waiting leaves the frame pending, for the caller to collect
                with interrupts_deferred():  # an interrupt after the read leaves the reply here, for the next call
                    self._replies.append(self._read())
            except BackendUnavailableError:
                self._pending.clear()  # the child is gone: nothing pending will come back
                raise
        self._pending.popleft()
        return cast(BackendResult, self._payload(self._replies.popleft()))

    def report(self, timeout_s: float = REPLY_TIMEOUT_S) -> BackendReport | BackendUnavailable:
        """The estimator's report (collect every pending frame first); says so when the child is gone or frames
        are still pending."""
        if self._pending:  # a run that failed while frames were in flight: its report must still be written
            return BackendUnavailable(f"{len(self._pending)} frames still pending")
        try:
            return cast(BackendReport, self._ask(ReportRequest(), timeout_s))
        except BackendUnavailableError as exc:
            return BackendUnavailable(str(exc))

    def finish(self, timeout_s: float = REPLY_TIMEOUT_S) -> list[StateEstimate]:
        """The smoothed states of the keyframes still in the window (collect every pending frame first); none when
        the child is gone or frames are still pending."""
        if self._pending:
            return []
        try:
            return cast(list[StateEstimate], self._ask(FinishRequest(), timeout_s))
        except BackendUnavailableError as exc:
            log.warning("the last window's smoothed keyframes are lost: %s", exc)
            return []

    def _ask(self, request: ReportRequest | FinishRequest, timeout_s: float) -> object:
        """The answer to `request`, inline or from the child; `BackendUnavailableError` when the child is gone,
        failed or gave no answer in `timeout_s`."""
        if self._estimator is not None:
            return _handle(self._estimator, request)
        assert self._conn is not None  # no estimator here: the backend is the child
        if self._conn.closed:
            raise BackendUnavailableError("backend process was stopped")
        try:
            with interrupts_deferred():  # question and answer as one: an answer left in the pipe answers the next
                self._conn.send(request)
                self._wait(timeout_s)
                return self._payload(self._read())
        except (MdvioError, OSError) as exc:
            raise BackendUnavailableError(str(exc)) from None

    def close(self) -> None:
        """Stop the child (collect the pending frames first, or their poses are lost)."""
        if self._conn is None or self._conn.closed:
            return
        with contextlib.suppress(OSError):  # already gone
            self._conn.send(StopRequest())
        self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.kill()
        self._conn.close()

    def _wait(self, timeout_s: float) -> None:
        """Until the child's next reply is in the pipe; `BackendUnavailableError` when it dies or hangs (then it is
        stopped)."""
        deadline = time.monotonic() + timeout_s
        assert self._conn is not None  # only the process mode waits for replies
        try:
            # A child that dies before it took its end of the pipe (spawn) leaves no EOF to wait for: poll.
            while not self._conn.poll(min(_ALIVE_CHECK_S, timeout_s)):
                if not self._process.is_alive():
                    raise EOFError
                if time.monotonic() >= deadline:
                    self._process.kill()
                    self._conn.close()
                    raise BackendUnavailableError(f"backend process gave no answer in {timeout_s:g} s; stopped it")
        except (EOFError, OSError):
            raise self._ended() from None

    def _read(self) -> Answer | Failure:
        assert self._conn is not None  # only the process mode reads replies
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            raise self._ended() from None

    def _ended(self) -> BackendUnavailableError:
        return BackendUnavailableError(f"backend process ended unexpectedly (exit code {self._process.exitcode})")

    @staticmethod
    def _payload(reply: Answer | Failure) -> object:
        if isinstance(reply, Failure):
            raise BackendFailedError(f"backend failed: {reply.kind}: {reply.message}")
        return reply.value
