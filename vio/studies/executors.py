"""Where a batch's pairs run: in this process, in local worker processes, or as Ray tasks on a cluster.

Each executor takes `(index, job)` items and yields `(index, row)` as pairs finish, in any order. Local workers
are spawned, not forked: a worker forks its own backend child per run (`vio.pipeline.backend_worker`), and a fork of a
process with torch's thread pool running is unsafe; spawned workers also start without the caller's state.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections import deque
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from mdvio.errors import InputError
from mdvio.vio.studies.jobs import (
    THREAD_VARIABLES,
    Job,
    failed_row,
    run_job,
    run_job_detached,
    set_threads,
    store_files,
)

_ATTEMPTS = 2  # a pair whose worker process died is tried once more (the death may have been its neighbour's)


class Executor(Protocol):
    """Runs jobs; yields `(index, row)` as each finishes."""

    def run(self, items: list[tuple[int, Job]]) -> Iterator[tuple[int, dict]]:
        """Run every item; yield its index and row when it is done."""
        ...


def available_cores() -> int:
    """CPU cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def threads_per_worker(workers: int, cores: int | None = None) -> int:
    """Compute threads of each of `workers` concurrent runs so that together they fill the cores, at least 1."""
    return max(1, (cores or available_cores()) // max(1, workers))


class InlineExecutor:
    """Every pair in this process, one after the other (`vio ablate`'s default; threads as configured)."""

    def run(self, items: list[tuple[int, Job]]) -> Iterator[tuple[int, dict]]:
        """Run the items in order."""
        for index, job in items:
            yield index, run_job(job)


@contextlib.contextmanager
def _thread_environment(threads: int) -> Iterator[None]:
    """OpenMP-style thread variables for the spawned workers (read when their libraries load), restored after."""
    old = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update({name: str(threads) for name in THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in old.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class LocalExecutor:
    """`workers` spawned processes on this machine, each run given `threads` compute threads."""

    def __init__(self, workers: int, threads: int | None = None) -> None:
        if workers < 1:
            raise InputError(f"--workers {workers}: needs at least 1")
        self.workers = workers
        self.threads = threads or threads_per_worker(workers)

    def run(self, items: list[tuple[int, Job]]) -> Iterator[tuple[int, dict]]:
        """Run the items, at most `workers` at a time; a dead worker costs only the pairs it was running."""
        queue = deque(items)
        attempts: dict[int, int] = {}
        with _thread_environment(self.threads):
            while queue:
                pool = ProcessPoolExecutor(
                    self.workers,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_init_worker,
                    initargs=(self.threads,),
                )
                try:
                    yield from self._drain(pool, queue, attempts)
                except BaseException:
                    _stop(pool)
                    raise
                pool.shutdown(wait=True)

    def _drain(
        self, pool: ProcessPoolExecutor, queue: deque[tuple[int, Job]], attempts: dict[int, int]
    ) -> Iterator[tuple[int, dict]]:
        """Feed the pool from the queue until it is empty or the pool broke (its running items requeued)."""
        running: dict[Future, tuple[int, Job]] = {}
        while queue or running:
            while queue and len(running) < self.workers:  # no backlog in the pool: a break loses only what runs
                index, job = queue.popleft()
                running[pool.submit(run_job, job, self.threads)] = (index, job)
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = False
            for future in done:
                index, job = running.pop(future)
                try:
                    yield index, future.result()
                except BrokenProcessPool:
                    broken = True
                    attempts[index] = attempts.get(index, 0) + 1
                    if attempts[index] >= _ATTEMPTS:
                        yield index, failed_row(job, "its worker process died (killed, or out of memory?)")
                    else:
                        queue.appendleft((index, job))
            if broken:
                for future, item in running.items():  # the pool is gone: what still ran goes back in the queue
                    future.cancel()
                    queue.appendleft(item)
                return


def _init_worker(threads: int) -> None:
    """A pool worker: its share of the cores; Ctrl-C is the batch's to handle (it then ends the workers), so a
    worker never dies of it mid-queue or prints its own traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    set_threads(threads)


def _stop(pool: ProcessPoolExecutor) -> None:
    """End the pool's workers now. SIGKILL, not SIGTERM: a pair they were running is rerun from an empty folder
    anyway, and a signal turned into KeyboardInterrupt can land in a finaliser, be swallowed, and leave the
    worker running on (its backend child ends with it: `vio.pipeline.backend_worker` asks for that)."""
    processes = list(getattr(pool, "_processes", {}).values())  # the executor keeps no public handle on them
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.kill()
    pool.shutdown(wait=True, cancel_futures=True)


def import_ray() -> Any:
    """The `ray` module, or a one-line error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise InputError("--ray needs the ray package: pip install 'mdvio[ray]' (or pip install ray)") from None
    return ray


class RayExecutor:
    """Each pair a Ray task on the cluster at `address` (`local`: start one on this machine; none when Ray is
    already initialised). The inputs must be at the same path on the workers; each run's files come back here."""

    def __init__(self, address: str | None, threads: int = 1) -> None:
        self.ray = import_ray()
        self.address = address
        self.threads = threads

    def run(self, items: list[tuple[int, Job]]) -> Iterator[tuple[int, dict]]:
        """Submit every item; yield each row when its task is done and its files are stored."""
        ray = self.ray
        if not ray.is_initialized():
            local = self.address in (None, "", "local")
            try:
                ray.init(address=None if local else self.address, log_to_driver=False)
            except ConnectionError as err:
                raise InputError(f"--ray {self.address}: no Ray cluster there ({err})") from None
        task = ray.remote(num_cpus=self.threads, max_retries=1)(run_job_detached)
        pending = {task.remote(job, self.threads): (index, job) for index, job in items}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                index, job = pending.pop(done[0])
                try:
                    row, files = ray.get(done[0])
                except ray.exceptions.RayError as err:
                    yield index, failed_row(job, f"ray task failed: {str(err).splitlines()[0]}")
                    continue
                store_files(job, files)
                yield index, row
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
