"""Generate one synthetic sequence on disk in the EuRoC layout, plus labels and a Cityscapes-layout copy.

Layout under `out_dir`:
    mav0/cam0/{sensor.yaml, data.csv, data/<t_ns>.png, labels/<t_ns>.png (motion ids 0/1/2/255),
               moving_now/<t_ns>.png (1 where the surface moves at that instant, 0 where not, 255 where labels void)}
    mav0/imu0/{sensor.yaml, data.csv}
    mav0/state_groundtruth_estimate0/data.csv     (IMU rate, with velocity and the true biases)
    groundtruth.txt                               (TUM, T_W_B at each frame's time on the IMU clock)
    cityscapes/{leftImg8bit,gtFine}/train/<city>/<city>_000000_<k>_{leftImg8bit,gtFine_labelIds}.png

With `time_offset_s` (Kalibr's `timeshift_cam_imu`, t_imu = t_cam + shift), the images are those of the offset-free
sequence, stamped by a camera clock that is `time_offset_s` behind the IMU's; `cam0/sensor.yaml` states the offset.
`stated_time_offset_s` and `extrinsic_error` make only `cam0/sensor.yaml` wrong by a known amount: the images, stamps,
IMU and ground truth are those of the true calibration (to test how a run copes with a wrong calibration file).

Hard motion (issue 40): the motion styles of `hard_motion` (a camera that only rotates, whip pans), `stops` (the
body halts mid-run), `blackouts` (stretches of black or saturated frames: a covered lens, a tunnel exit; labels void
there) and `exposure_s` (motion blur: each frame the mean of sub-frames over the exposure, as many as its image
motion needs).
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mdvio.calib.camera import CameraModel, make_camera
from mdvio.calib.euroc_defaults import (
    EUROC_CAM0_INTRINSICS,
    EUROC_CAM0_RADTAN,
    EUROC_CAM0_RATE_HZ,
    EUROC_CAM0_RESOLUTION,
    EUROC_IMU_NOISE,
    EUROC_T_B_C0,
)
from mdvio.calib.euroc_yaml import write_euroc_camera_yaml, write_euroc_imu_yaml
from mdvio.calib.imu_noise import ImuNoise
from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.calib.transform import extrinsic_error_T
from mdvio.classes import VOID
from mdvio.datasets.euroc.writer import write_camera_csv, write_groundtruth_csv, write_imu_csv, write_png
from mdvio.datasets.synthetic.hard_motion import ROTATION_STYLES, make_rotation_trajectory
from mdvio.datasets.synthetic.imu_sim import SimulatedImu, simulate_imu
from mdvio.datasets.synthetic.motion import BodyTrajectory, make_trajectory
from mdvio.datasets.synthetic.presets import get_preset
from mdvio.datasets.synthetic.scene import RenderedFrame, SyntheticScene
from mdvio.datasets.synthetic.world import World, make_world
from mdvio.errors import MdvioError
from mdvio.eval.trajectory_io import write_tum_exact

DEFAULT_T0_NS = 1_600_000_000_000_000_000  # first stamp; any large epoch-like value
BLACKOUT_GRAY = {"dark": 0, "white": 255}
BLUR_STEP_PX = 1.5  # motion blur: one sub-frame per this much image motion over the exposure
MAX_BLUR_SUBFRAMES = 16


@dataclass
class SynthConfig:
    """Everything that decides a sequence's bytes."""

    preset: str = "dynamic"
    seed: int = 0
    duration_s: float | None = None  # None: the preset's default
    motion: str = "handheld"
    distortion: str = "radtan"  # or "none"
    static_start_s: float = 0.0
    imu_noise: ImuNoise = field(default_factory=lambda: EUROC_IMU_NOISE)
    camera_rate_hz: float = EUROC_CAM0_RATE_HZ
    t0_ns: int = DEFAULT_T0_NS
    cityscapes_every: int = 1  # write every k-th frame into cityscapes/ (0: none)
    time_offset_s: float = 0.0  # camera-IMU offset, t_imu = t_cam + time_offset_s
    stated_time_offset_s: float | None = None  # the offset cam0/sensor.yaml states (None: the true time_offset_s)
    # (roll,pitch,yaw[,x,y,z]) deg,m: sensor.yaml T_BS = T_B_C_true @ T_err, T_err camera-frame Rz(yaw)Ry(pitch)Rx(roll)
    extrinsic_error: tuple[float, ...] | None = None
    stops: tuple[tuple[float, float], ...] = ()  # (start s, still s): the body halts mid-run
    blackouts: tuple[tuple[float, float, str], ...] = ()  # (start s, length s, "dark" | "white")
    exposure_s: float = 0.0  # motion blur over this exposure (0: none)

    def resolved_duration_s(self) -> float:
        """The duration, the preset's default when unset."""
        return get_preset(self.preset).default_duration_s if self.duration_s is None else float(self.duration_s)


def euroc_camera(distortion: str) -> CameraModel:
    """EuRoC cam0's intrinsics with its radtan distortion, or none."""
    if distortion not in ("radtan", "none"):
        raise MdvioError(f"--distortion {distortion!r}: use radtan or none")
    dist = EUROC_CAM0_RADTAN if distortion == "radtan" else np.zeros(4)
    return make_camera("radtan", EUROC_CAM0_INTRINSICS, dist, EUROC_CAM0_RESOLUTION)


def camera_stamps_ns(duration_s: float, rate_hz: float, t0_ns: int) -> np.ndarray:
    """Frame stamps `t0_ns + round(k * 1e9 / rate_hz)` within `[0, duration_s]`."""
    n = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return t0_ns + np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


def check_output_dir(out_dir: Path, overwrite: bool) -> None:
    """MdvioError when `out_dir` exists, is not empty, and `overwrite` is off."""
    if out_dir.exists() and not out_dir.is_dir():
        raise MdvioError(f"--out {out_dir}: exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not overwrite:
        raise MdvioError(f"--out {out_dir}: folder is not empty (pass --overwrite to write into it)")


def remove_sequence(out_dir: Path) -> None:
    """Delete what `generate_sequence` writes under `out_dir` (`mav0/`, `groundtruth.txt`), nothing else."""
    shutil.rmtree(Path(out_dir) / "mav0", ignore_errors=True)
    (Path(out_dir) / "groundtruth.txt").unlink(missing_ok=True)


def generate_sequence(config: SynthConfig, out_dir: Path, world: World | None = None, progress: bool = True) -> Path:
    """Write the sequence for `config` under `out_dir` and return `out_dir`. `world` overrides the preset's world
    (e.g. with an added test pattern)."""
    duration_s = config.resolved_duration_s()
    if not (config.imu_noise.rate_hz > 0 and config.camera_rate_hz > 0 and 0 < duration_s < math.inf):
        raise MdvioError("duration and rates must be positive")
    scene = make_scene(config, world)
    traj, camera = scene.trajectory, scene.camera
    assert traj is not None  # make_scene always gives the scene a trajectory
    sensor = stated_camera_sensor(config, camera)
    imu = simulate_imu(traj, config.imu_noise, config.seed, t0_ns=config.t0_ns)
    mav0 = Path(out_dir) / "mav0"
    write_imu_and_groundtruth(mav0, traj, imu, config)
    seen_t_ns = camera_stamps_ns(duration_s, config.camera_rate_hz, config.t0_ns)  # on the IMU clock
    write_tum_exact(
        Path(out_dir) / "groundtruth.txt", seen_t_ns, traj.sample((seen_t_ns - config.t0_ns) * 1e-9).T_W_B()
    )
    _write_frames(out_dir, sensor, scene, seen_t_ns, config, progress)
    return Path(out_dir)


def stated_camera_sensor(config: SynthConfig, camera: CameraModel) -> CameraSensor:
    """The cam0 calibration `cam0/sensor.yaml` states: the true one, unless `config` asks for a wrong offset or
    extrinsic (the images are always rendered with the true ones)."""
    T_B_C = EUROC_T_B_C0 if config.extrinsic_error is None else EUROC_T_B_C0 @ extrinsic_error_T(config.extrinsic_error)
    shift = config.time_offset_s if config.stated_time_offset_s is None else config.stated_time_offset_s
    return CameraSensor(camera, T_B_C, config.camera_rate_hz, timeshift_cam_imu_s=shift, name="cam0")


def make_scene(config: SynthConfig, world: World | None = None) -> SyntheticScene:
    """The renderable scene of `config`: its preset's world (or `world`), trajectory and EuRoC cam0."""
    preset = get_preset(config.preset)
    duration_s = config.resolved_duration_s()
    traj: BodyTrajectory
    if config.motion in ROTATION_STYLES:
        traj = make_rotation_trajectory(
            config.motion, duration_s, config.seed, EUROC_T_B_C0[:3, 3], config.static_start_s, config.stops
        )
    else:
        traj = make_trajectory(
            config.motion, duration_s, config.seed, preset.loop, config.static_start_s, stops=config.stops
        )
    world = make_world(preset.world, config.seed) if world is None else world
    return SyntheticScene(world, euroc_camera(config.distortion), EUROC_T_B_C0, traj)


def write_imu_and_groundtruth(mav0: Path, traj: BodyTrajectory, imu: SimulatedImu, config: SynthConfig) -> None:
    """`imu0/` (data and `config.imu_noise`'s sensor.yaml) and `state_groundtruth_estimate0/` (the trajectory at the
    IMU stamps, with the true biases) under `mav0`."""
    write_imu_csv(mav0 / "imu0", imu.imu)
    write_euroc_imu_yaml(mav0 / "imu0" / "sensor.yaml", ImuSensor(config.imu_noise), comment="mdvio synthetic IMU")
    motion = traj.sample((imu.imu.t_ns - config.t0_ns) * 1e-9)
    gt_dir = mav0 / "state_groundtruth_estimate0"
    write_groundtruth_csv(gt_dir, imu.imu.t_ns, motion.T_W_B(), motion.v_W, imu.bias_gyro, imu.bias_accel)


def _write_frames(out_dir, sensor, scene: SyntheticScene, seen_t_ns: np.ndarray, config: SynthConfig, progress) -> None:
    """Render each frame at its IMU-clock time `seen_t_ns`; files and data.csv carry the camera's stamp."""
    cam_t_ns = seen_t_ns - round(config.time_offset_s * 1e9)
    cam_dir = Path(out_dir) / "mav0" / "cam0"
    for sub in ("data", "labels", "moving_now"):
        (cam_dir / sub).mkdir(parents=True, exist_ok=True)
    write_euroc_camera_yaml(cam_dir / "sensor.yaml", sensor, comment="mdvio synthetic cam0")
    write_camera_csv(cam_dir, cam_t_ns)
    city = f"synth{config.seed}"
    cs_dirs = [Path(out_dir) / "cityscapes" / kind / "train" / city for kind in ("leftImg8bit", "gtFine")]
    if config.cityscapes_every > 0:
        for d in cs_dirs:
            d.mkdir(parents=True, exist_ok=True)
    stamps = tqdm(cam_t_ns, desc="vio synth", unit="frame", disable=not progress)
    for k, (t_ns, seen_ns) in enumerate(zip(stamps, seen_t_ns, strict=True)):
        frame = render_frame(scene, (int(seen_ns) - config.t0_ns) * 1e-9, config)
        write_png(cam_dir / "data" / f"{int(t_ns)}.png", frame.gray)
        write_png(cam_dir / "labels" / f"{int(t_ns)}.png", frame.motion_labels)
        write_png(cam_dir / "moving_now" / f"{int(t_ns)}.png", frame.moving_now)
        if config.cityscapes_every > 0 and k % config.cityscapes_every == 0:
            stem = f"{city}_000000_{k:06d}"
            write_png(cs_dirs[0] / f"{stem}_leftImg8bit.png", frame.gray)
            write_png(cs_dirs[1] / f"{stem}_gtFine_labelIds.png", frame.label_ids)


def render_frame(scene: SyntheticScene, t_s: float, config: SynthConfig) -> RenderedFrame:
    """The frame at `t_s` as the camera records it: blurred over `config.exposure_s`, black or saturated inside a
    blackout (its labels void)."""
    frame = scene.render(t_s)
    for start, length, kind in config.blackouts:
        if start <= t_s < start + length:
            frame.gray[:] = BLACKOUT_GRAY[kind]
            frame.motion_labels[:] = VOID
            frame.moving_now[:] = VOID
            return frame
    if config.exposure_s > 0:
        frame.gray = _blurred(scene, t_s, config.exposure_s, frame.gray)
    return frame


def _blurred(scene: SyntheticScene, t_s: float, exposure_s: float, gray: np.ndarray) -> np.ndarray:
    """The mean of sub-frames over `[t_s - exposure_s / 2, t_s + exposure_s / 2]` (`gray` is the one at `t_s`),
    one per `BLUR_STEP_PX` of image motion the camera's rotation makes over the exposure (its translation moves
    the image far less)."""
    assert scene.trajectory is not None, "make_scene gives every scene a trajectory"
    omega = np.linalg.norm(scene.trajectory.sample(np.array([t_s])).omega_B[0])
    n = int(min(np.ceil(omega * exposure_s * scene.camera.fx / BLUR_STEP_PX), MAX_BLUR_SUBFRAMES))
    if n <= 1:
        return gray
    offsets = (np.arange(n) + 0.5) / n - 0.5
    acc = np.zeros(gray.shape, np.float32)
    for dt in offsets * exposure_s:
        acc += scene.render(t_s + dt).gray
    return np.clip(np.round(acc / n), 0, 255).astype(np.uint8)
