"""Classifications in flight: MD-Net's pass over frame k runs in a thread while frames k+1 .. k+d are tracked.

The frontend submits a classified frame's image here with what it needs at the verdict: the live tracks it is to
re-check and the new corners waiting for a class, both at their frame-k pixels. Frame k+d collects the analysis
(waiting for it if the pass is not done), so the verdicts, and everything after them, are the same however long
the pass took: a run gives the same trajectory on a fast or a loaded machine. One worker thread: passes run one
at a time, in submission order (torch's own threads parallelise the pass).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from mdvio.frontend.classifiers import ImageAnalysis

# (the classifier's analysis, the one giving MD-Net descriptors, the pass's ms)
Analyses = tuple[ImageAnalysis | None, ImageAnalysis | None, float]


@dataclass
class PendingClassification:
    """One classified frame whose verdict has not arrived: its image, stamp and the tracks it judges."""

    due_frame: int  # the frame index at which the verdict is applied
    t_ns: int  # the classified frame's camera stamp
    image: np.ndarray  # its image (descriptors other than MD-Net's are computed on it)
    checked_ids: np.ndarray  # (M,) tracks with a class that the pass re-checks
    checked_uv: np.ndarray  # (M, 2) their pixels in the classified frame
    new_ids: np.ndarray  # (P,) corners detected on that frame, waiting for a class (pending tracks)
    new_uv: np.ndarray  # (P, 2) their pixels there
    result: Future[Analyses]


class VerdictQueue:
    """Runs `analyse(image, t_ns)` in one worker thread; the frames' jobs come back in order when due."""

    def __init__(self, analyse: Callable[[np.ndarray, int], tuple[ImageAnalysis | None, ImageAnalysis | None]]):
        self._analyse = analyse
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mdnet")
        self._jobs: deque[PendingClassification] = deque()

    def submit(
        self,
        due_frame: int,
        t_ns: int,
        image: np.ndarray,
        checked: tuple[np.ndarray, np.ndarray],
        new: tuple[np.ndarray, np.ndarray],
    ) -> None:
        """Start the pass over `image`; its verdict is due at frame `due_frame`. `checked` and `new` are
        `(ids, uv)` of the tracks to re-check and of the corners waiting for a class."""
        result = self._pool.submit(self._timed, image, t_ns)
        self._jobs.append(PendingClassification(due_frame, t_ns, image, *checked, *new, result))

    def due(self, frame_index: int) -> list[tuple[PendingClassification, Analyses, float]]:
        """The jobs due by `frame_index`, oldest first, each with its analyses and the ms this thread waited."""
        ready = []
        while self._jobs and self._jobs[0].due_frame <= frame_index:
            job = self._jobs.popleft()
            tic = time.perf_counter()
            analyses = job.result.result()
            ready.append((job, analyses, 1e3 * (time.perf_counter() - tic)))
        return ready

    def close(self) -> None:
        """Drop the jobs not yet due and stop the thread (a pass under way finishes first)."""
        for job in self._jobs:
            job.result.cancel()
        self._jobs.clear()
        self._pool.shutdown(wait=True)

    def _timed(self, image: np.ndarray, t_ns: int) -> Analyses:
        tic = time.perf_counter()
        analysis, desc_analysis = self._analyse(image, t_ns)
        return analysis, desc_analysis, 1e3 * (time.perf_counter() - tic)
