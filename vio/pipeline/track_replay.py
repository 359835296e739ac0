"""The track-file pipeline: read a feature-track replay CSV, run the backend, write poses as they come.

`DIR/trajectory.txt` (TUM, body frame `T_W_B` per camera frame) is appended and flushed pose by pose,
`DIR/trajectory_smoothed.txt` keyframe by keyframe as each leaves the window, and `DIR/report.json` is valid at any
stop (see `vio.report.output`), so an interrupt or a crash loses no pose.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm

from mdvio.backend.config import BackendConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.calib.imu_noise import ImuNoise
from mdvio.datasets.track_file import read_track_file
from mdvio.types import StateEstimate
from mdvio.vio.report.output import RunOutput
from mdvio.vio.report.run_report import RunReport

log = logging.getLogger(__name__)


def run_track_file(
    sequence: str | Path,
    out_dir: str | Path,
    config: BackendConfig | None = None,
    imu_noise: ImuNoise = EUROC_IMU_NOISE,
    progress: bool = True,
    on_pose: Callable[[StateEstimate], None] | None = None,
) -> RunReport:
    """Run the backend on a replay CSV; returns the report that is also saved as `out_dir/report.json`.

    The replay file carries no IMU datasheet, so `imu_noise` defaults to EuRoC's (the bundled file is EuRoC V1_01).
    `on_pose` is called after each pose is on disk (progress displays, live consumers).
    """
    sequence, out_dir = Path(sequence), Path(out_dir)
    tracks = read_track_file(sequence)
    config = config or BackendConfig()
    fx = float(tracks.intrinsics[0])
    focal_px = fx if fx == fx else NOMINAL_FOCAL_PX  # NaN: the file names no intrinsics
    estimator = VioEstimator(tracks.T_B_C, focal_px, imu_noise, config)
    estimator.add_imu(tracks.imu)
    base = RunReport(
        sequence=str(sequence),
        frames=len(tracks.frames),
        imu_noise=dataclasses.asdict(imu_noise),
        focal_px=focal_px,  # calibration, not config: recorded beside it
    )
    with RunOutput(out_dir, base) as out:
        try:
            for frame in tqdm(tracks.frames, desc="vio run", unit="frame", disable=not progress, leave=False):
                for state in estimator.add_frame(frame):
                    out.write(state)
                    if on_pose is not None:
                        on_pose(state)
                out.write_smoothed(estimator.pop_smoothed())
        finally:
            out.write_smoothed(estimator.finish())  # also on an interrupt: the window's estimates are sound
            out.report.backend = estimator.report()
            out.report.config = dataclasses.asdict(config)
    report = out.report
    log.info("wrote %d poses to %s", report.poses_written, out_dir / "trajectory.txt")
    return report
