"""Reading speed of a bag against the same data as a folder: the real EuRoC excerpt written as a ROS 1 bag
(`Image`, `CompressedImage` PNG) and a ROS 2 MCAP bag, each opened and every cam0 frame decoded in time order
through the pipeline's prefetcher, best of `--repeats`. Prints open seconds and decoded frames per second.

    python bench/bench_bag_read.py [--repeats 3] [--data ../shared/data/euroc_v101_micro]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.open_sequence import BagTopics, open_sequence
from mdvio.datasets.rosbag.writer import BagLayout, write_bag
from mdvio.shared_data import shared_data
from mdvio.vio.pipeline.prefetch import Prefetcher

DEFAULT_DATA = Path(shared_data("euroc_v101_micro"))


def measure(path: Path, want: BagTopics | None) -> tuple[float, float]:
    """`(open s, decoded frames/s)` for one read of the sequence at `path`."""
    tic = time.perf_counter()
    seq = open_sequence(path, want)
    opened = time.perf_counter() - tic
    frames = seq.frames(0)
    tic = time.perf_counter()
    prefetch = Prefetcher(frames)
    n = sum(image is not None for _, image, _ in prefetch)
    prefetch.close()
    assert n == len(frames), f"{path}: {len(frames) - n} frames did not decode"
    return opened, n / (time.perf_counter() - tic)


def main() -> None:
    """Write the bags, read each kind `--repeats` times, print the best numbers side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    args = parser.parse_args()
    from mdvio.calib.convert import read_calibration, write_calibration

    seq = open_euroc(args.data)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        write_calibration("kalibr", root, read_calibration("euroc", args.data))
        want = BagTopics(calib=root / "camchain-imucam.yaml", imu_calib=root / "imu.yaml")
        inputs: dict = {"folder (PNG files)": (args.data, None)}
        for name, layout in (
            ("ROS 1 bag, Image mono8", BagLayout()),
            ("ROS 1 bag, CompressedImage PNG", BagLayout(compressed=True)),
            ("ROS 2 MCAP, Image mono8", BagLayout(ros2=True)),
        ):
            stem = name.replace(" ", "_").replace(",", "")
            inputs[name] = (write_bag(seq, root / (stem if layout.ros2 else stem + ".bag"), layout), want)
        print(f"{len(seq.frames(0))} cam0 frames 752x480, {len(seq.imu)} IMU samples; best of {args.repeats}")
        print(f"{'input':34s} {'open s':>8s} {'frames/s':>9s}")
        for name, (path, topics) in inputs.items():
            runs = [measure(path, topics) for _ in range(args.repeats)]
            print(f"{name:34s} {min(r[0] for r in runs):8.2f} {max(r[1] for r in runs):9.1f}")


if __name__ == "__main__":
    main()
