"""Images decoded a few frames ahead in a worker thread (OpenCV's decoders release the GIL)."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Generic, TypeVar, overload

import numpy as np

from mdvio.types import Frame


def load_pair(frames: tuple[Frame, Frame | None]) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Decode a `(left, right or None)` pair of frames."""
    left, right = frames
    return left.load(), None if right is None else right.load()


_Item = TypeVar("_Item")
_Loaded = TypeVar("_Loaded")


def _timed(load: Callable[[_Item], _Loaded], item: _Item) -> tuple[_Loaded, float]:
    tic = time.perf_counter()
    result = load(item)
    return result, 1e3 * (time.perf_counter() - tic)


class Prefetcher(Generic[_Item, _Loaded]):
    """Iterates `(frame, image or None, decode ms)` in order, keeping `depth` decodes in flight.

    Only `depth` images are held at a time, so a long sequence does not fill memory. `load` decodes one item
    (`Frame.load`; `load_pair` for `(left, right or None)` frame pairs).
    """

    @overload
    def __init__(self: Prefetcher[Frame, np.ndarray | None], frames: Iterable[Frame], depth: int = 2) -> None: ...

    @overload
    def __init__(self, frames: Iterable[_Item], depth: int = 2, *, load: Callable[[_Item], _Loaded]) -> None: ...

    def __init__(self, frames: Iterable, depth: int = 2, load: Callable = Frame.load) -> None:
        self._frames: Iterator[_Item] = iter(frames)
        self._load: Callable[[_Item], _Loaded] = load
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="decode")
        self._queue: deque[tuple[_Item, Future[tuple[_Loaded, float]]]] = deque()
        for _ in range(max(1, depth)):
            self._submit_next()

    def _submit_next(self) -> None:
        frame = next(self._frames, None)
        if frame is not None:
            self._queue.append((frame, self._pool.submit(_timed, self._load, frame)))

    def __iter__(self) -> Iterator[tuple[_Item, _Loaded, float]]:
        while self._queue:
            frame, future = self._queue.popleft()
            self._submit_next()
            image, ms = future.result()
            yield frame, image, ms

    def close(self) -> None:
        """Drop the decodes not started yet and stop the thread."""
        self._pool.shutdown(wait=True, cancel_futures=True)
