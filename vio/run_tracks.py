"""The track-file pipeline: read a feature-track replay CSV, run the backend, write poses as they come.

`DIR/trajectory.txt` (TUM, body frame `T_W_B` per camera frame) is appended and flushed pose by pose, and
`DIR/report.json` is written at the end, also when the run is interrupted or crashes, so no pose is lost.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm

from backend.config import BackendConfig
from backend.estimator import VioEstimator
from calib.euroc_defaults import EUROC_IMU_NOISE
from calib.imu_noise import ImuNoise
from datasets.track_file import read_track_file
from eval.trajectory_io import TumWriter
from vio.types import StateEstimate

log = logging.getLogger(__name__)


def _write_report(path: Path, report: dict) -> None:
    path.write_text(json.dumps(report, indent=2, default=float) + "\n")


def run_track_file(
    sequence: str | Path,
    out_dir: str | Path,
    config: BackendConfig | None = None,
    imu_noise: ImuNoise = EUROC_IMU_NOISE,
    progress: bool = True,
    on_pose: Callable[[StateEstimate], None] | None = None,
) -> dict:
    """Run the backend on a replay CSV; returns the report that is also saved as `out_dir/report.json`.

    The replay file carries no IMU datasheet, so `imu_noise` defaults to EuRoC's (the bundled file is EuRoC V1_01).
    `on_pose` is called after each pose is on disk (progress displays, live consumers).
    """
    sequence, out_dir = Path(sequence), Path(out_dir)
    tracks = read_track_file(sequence)
    config = config or BackendConfig()
    if tracks.intrinsics[0] == tracks.intrinsics[0]:  # not NaN: express pixel tunables with the real focal
        config = dataclasses.replace(config, focal_px=float(tracks.intrinsics[0]))
    out_dir.mkdir(parents=True, exist_ok=True)
    estimator = VioEstimator(tracks.T_B_C, imu_noise, config)
    estimator.add_imu(tracks.imu)
    report = {"sequence": str(sequence), "status": "running", "frames": len(tracks.frames), "poses_written": 0}
    tic = time.perf_counter()
    with TumWriter(out_dir / "trajectory.txt") as writer:
        try:
            for frame in tqdm(tracks.frames, desc="vio run", unit="frame", disable=not progress):
                for state in estimator.add_frame(frame):
                    writer.write(state.t_ns * 1e-9, state.T_W_B)
                    if on_pose is not None:
                        on_pose(state)
            report["status"] = "ok"
        except KeyboardInterrupt:
            report["status"] = "interrupted"
            raise
        except Exception as err:
            report["status"] = f"crashed: {type(err).__name__}: {err}"
            raise
        finally:
            report["poses_written"] = writer.count
            report["wall_s"] = round(time.perf_counter() - tic, 3)
            report["backend"] = estimator.report()
            report["config"] = dataclasses.asdict(config)
            report["imu_noise"] = dataclasses.asdict(imu_noise)
            _write_report(out_dir / "report.json", report)
    log.info("wrote %d poses to %s", report["poses_written"], out_dir / "trajectory.txt")
    return report
