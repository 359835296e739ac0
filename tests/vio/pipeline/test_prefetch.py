"""Images decoded ahead: in order, a bounded number in flight, undecodable frames passed on as None."""

import threading

import numpy as np

from mdvio.types import Frame
from mdvio.vio.pipeline.prefetch import Prefetcher


def test_frames_come_in_order_with_few_decoded_ahead():
    loaded: list[int] = []
    lock = threading.Lock()

    def load(path: str) -> np.ndarray | None:
        with lock:
            loaded.append(int(path))
        return None if path == "3" else np.full((2, 2), int(path), np.uint8)

    frames = [Frame(t_ns=i, cam_id=0, path=str(i), loader=load) for i in range(8)]
    ahead = Prefetcher(frames, depth=2)
    seen = []
    try:
        for frame, image, ms in ahead:
            assert len(loaded) <= len(seen) + 3  # this frame, and at most `depth` after it
            seen.append(frame.t_ns)
            assert (image is None) == (frame.t_ns == 3) and ms >= 0
            assert image is None or image[0, 0] == frame.t_ns
    finally:
        ahead.close()
    assert seen == list(range(8)) and sorted(loaded) == list(range(8))
