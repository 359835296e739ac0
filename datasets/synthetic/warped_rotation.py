"""Rotation-only footage from real images: a virtual pinhole camera that only turns about a real camera's centre.

For a camera that only rotates, the image it sees is the real one warped by the homography `K_v R_S_V K_v^-1`
(virtual pixel -> ray -> source camera -> source distortion and projection), exactly and at any depth, since
both cameras share one centre. The source recording (an EuRoC/ASL folder with ground truth) stands: its camera
centre is the mean over the excerpt, and the real frames, played forwards and backwards (0, 1, ..., n-1, n-2,
...), keep their sensor noise and lighting. A standing body still turns a little (the EuRoC excerpt's MAV rocks
0.2 deg on its legs with its motors on), and that turn is in its images but not in the ground truth or the IMU made
here: the warp takes it out, measured from the images themselves (`measure_source_rotations`; the motion-capture
orientation does not match what the images show). Left in, it biased the gyro and cost the rotation 5x
(docs/results.md, issue #40); the source centre's millimetres of motion remain, as parallax under 0.1 px. The motion is
`hard_motion.make_rotation_trajectory` about the source camera's centre, the IMU `imu_sim.simulate_imu` with the
source IMU's noise densities, the virtual body that of the trajectory (`T_B_C` is the source cam0's).

Layout under `out_dir` (mono; `vio run --sequence out_dir` reads it):
    mav0/cam0/{sensor.yaml (source T_BS, virtual intrinsics, no distortion), data.csv, data/<t_ns>.png}
    mav0/imu0/{sensor.yaml, data.csv}
    mav0/state_groundtruth_estimate0/data.csv     (IMU rate, with velocity and the true biases)
    groundtruth.txt                               (TUM, T_W_B at each frame's stamp)
Stamps start at the source's first camera stamp.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from mdvio.calib.camera import CameraModel, make_camera
from mdvio.calib.euroc_yaml import write_euroc_camera_yaml
from mdvio.calib.imu_noise import ImuNoise
from mdvio.calib.sensors import CameraSensor
from mdvio.datasets.euroc.reader import EurocSequence, load_gray, open_euroc
from mdvio.datasets.euroc.writer import write_camera_csv, write_png
from mdvio.datasets.synthetic.hard_motion import RotationOnlyTrajectory, make_rotation_trajectory
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import BodyTrajectory
from mdvio.datasets.synthetic.sequence import SynthConfig, camera_stamps_ns, write_imu_and_groundtruth
from mdvio.errors import MdvioError
from mdvio.eval.trajectory_io import write_tum_exact

# the virtual focal length is the source's times this, and `hard_motion`'s angles are scaled by AMPLITUDE: a
# narrower view turning a few degrees (as a person looking about) stays inside what the source saw
# (`bench/make_rotation_footage.py` prints the share of pixels it did not see)
ZOOM = 1.6
AMPLITUDE = 0.2
OUTSIDE = -1.0  # map value for a virtual pixel the source does not see: cv2.remap fills it black
# the source's own turn: corners tracked from its first frame into each (forward-backward checked), the rotation fit
# to their bearings with the worst trimmed (a mover in view); a frame with fewer trusted corners is an error
MIN_SOURCE_CORNERS = 30
TRACK_CHECK_PX = 0.5


@dataclass
class SourceRig:
    """What the real recording gives the virtual one: its cam0 (model, `T_B_C`, rate), IMU noise, the frames'
    image paths, the first camera stamp, the ground-truth body poses over the frames `T_W_B_gt (N, 4, 4)`, the
    standing body's mean pose (`R_W_B0`, cam0 centre `c_W`) and each frame's camera rotation from the first's,
    measured from the images (`R_Sj_S0 (n_frames, 3, 3)`: first-frame directions in frame j's camera)."""

    camera: CameraModel
    T_B_C: np.ndarray
    rate_hz: float
    imu_noise: ImuNoise
    image_paths: list[str]
    t0_ns: int
    T_W_B_gt: np.ndarray
    R_W_B0: np.ndarray
    c_W: np.ndarray
    R_Sj_S0: np.ndarray

    @property
    def R_W_S(self) -> np.ndarray:
        """The orientation in the world of the source camera at its first frame (the reference the warp turns
        from; the body's mean orientation)."""
        return self.R_W_B0 @ self.T_B_C[:3, :3]


def read_source(source: Path) -> SourceRig:
    """The rig of the EuRoC/ASL folder `source`; MdvioError unless it has cam0 frames, imu0 and ground truth."""
    seq = open_euroc(source, cam1=False)
    if seq.groundtruth is None:
        raise MdvioError(f"{source}: no ground truth (state_groundtruth_estimate0/data.csv or groundtruth.txt)")
    frames = seq.frames(0)
    if len(frames) < 2:
        raise MdvioError(f"{source}: cam0 has {len(frames)} frame(s); at least 2 are needed")
    # half a frame either side: ground-truth stamps may be rounded (TUM keeps 10 us)
    half_ns = round(0.5e9 / seq.cam0.rate_hz)
    T_W_B = _groundtruth_over_frames(seq, frames[0].t_ns - half_ns, frames[-1].t_ns + half_ns)
    T_B_C = seq.cam0.T_B_C
    c_W = (T_W_B[:, :3, :3] @ T_B_C[:3, 3] + T_W_B[:, :3, 3]).mean(axis=0)
    R_W_B0 = Rotation.from_matrix(T_W_B[:, :3, :3]).mean().as_matrix()
    paths = [str(f.path) for f in frames]
    R_Sj_S0 = measure_source_rotations(paths, seq.cam0.camera)
    return SourceRig(
        seq.cam0.camera,
        T_B_C,
        seq.cam0.rate_hz,
        seq.imu_sensor.noise,
        paths,
        int(frames[0].t_ns),
        T_W_B,
        R_W_B0,
        c_W,
        R_Sj_S0,
    )


def measure_source_rotations(image_paths: list[str], camera: CameraModel) -> np.ndarray:
    """Each frame's camera rotation from the first's `(N, 3, 3)` (first-frame directions in frame j's camera), for
    a camera that stands (its centre fixed): corners of the first frame tracked into each frame, the rotation that
    best maps their bearings (Wahba's problem), refit without the corners beyond 3x the median misfit.
    MdvioError for an image that does not decode or a frame with too few corners to trust."""
    first = _load(image_paths[0])
    corners = cv2.goodFeaturesToTrack(first, maxCorners=600, qualityLevel=0.01, minDistance=8)
    if corners is None or len(corners) < MIN_SOURCE_CORNERS:
        raise MdvioError(f"{image_paths[0]}: too few corners to measure how the source camera turns")
    b0 = camera.unproject(corners.reshape(-1, 2))
    rotations = [np.eye(3)]
    for path in image_paths[1:]:
        image = _load(path)
        ahead, ok, _ = cv2.calcOpticalFlowPyrLK(first, image, corners, None, winSize=(21, 21), maxLevel=3)
        back, ok_back, _ = cv2.calcOpticalFlowPyrLK(image, first, ahead, None, winSize=(21, 21), maxLevel=3)
        good = (ok.ravel() == 1) & (ok_back.ravel() == 1)
        good &= np.linalg.norm((back - corners).reshape(-1, 2), axis=1) < TRACK_CHECK_PX
        bj = camera.unproject(ahead.reshape(-1, 2)[good])
        keep = np.isfinite(bj).all(axis=1)
        if keep.sum() < MIN_SOURCE_CORNERS:
            raise MdvioError(f"{path}: {keep.sum()} corners tracked from the first frame; the source must stand")
        b0_good = b0[good]
        for _ in range(3):
            R = Rotation.align_vectors(bj[keep], b0_good[keep])[0]
            misfit = np.linalg.norm(bj - R.apply(b0_good), axis=1)
            keep = misfit <= 3.0 * np.median(misfit[keep])
        rotations.append(Rotation.align_vectors(bj[keep], b0_good[keep])[0].as_matrix())
    return np.stack(rotations)


def _load(path: str) -> np.ndarray:
    image = load_gray(path)
    if image is None:
        raise MdvioError(f"{path}: the image does not decode")
    return image


def _groundtruth_over_frames(seq: EurocSequence, t_first_ns: int, t_last_ns: int) -> np.ndarray:
    """The ground-truth body poses within the frames' span `(N, 4, 4)`; MdvioError when none fall there."""
    gt = seq.groundtruth
    assert gt is not None  # read_source checked
    inside = (gt.t_ns >= t_first_ns) & (gt.t_ns <= t_last_ns)
    if not inside.any():
        raise MdvioError(f"{seq.root}: no ground-truth pose between the first and last cam0 frame")
    return gt.T_W_B[inside]


def source_motion(rig: SourceRig) -> tuple[float, float]:
    """How far the source body moves over its frames: the largest distance of its cam0 centre from the mean (m)
    and the largest angle of its orientation from the mean (deg), both from the ground truth."""
    T_W_B = rig.T_W_B_gt
    centres = T_W_B[:, :3, :3] @ rig.T_B_C[:3, 3] + T_W_B[:, :3, 3]
    angles = (Rotation.from_matrix(rig.R_W_B0).inv() * Rotation.from_matrix(T_W_B[:, :3, :3])).magnitude()
    return float(np.linalg.norm(centres - rig.c_W, axis=1).max()), float(np.degrees(angles.max()))


def virtual_camera(source: CameraModel, zoom: float = ZOOM) -> CameraModel:
    """The virtual pinhole camera: the source's resolution and principal point, its focal lengths times `zoom`,
    no distortion."""
    intrinsics = (source.fx * zoom, source.fy * zoom, source.cx, source.cy)
    return make_camera("radtan", intrinsics, np.zeros(4), source.resolution)


class RotationWarp:
    """Where the source camera sees each ray of the virtual one, for a rotation `R_S_V` between them."""

    def __init__(self, virtual: CameraModel, source: CameraModel) -> None:
        if np.any(virtual.dist != 0):
            raise ValueError("the virtual camera must be a pinhole without distortion")
        self.virtual, self.source = virtual, source
        self._r2_max = _widest_ray_r2(source)
        u, v = np.meshgrid(np.arange(virtual.width, dtype=float), np.arange(virtual.height, dtype=float))
        self._grid_rays = self.rays(np.column_stack([u.ravel(), v.ravel()]))

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Virtual pixels `(N, 2)` -> rays `K_v^-1 (u, v, 1)` in the virtual camera `(N, 3)`."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(self.virtual.K).T

    def to_source(self, uv: np.ndarray, R_S_V: np.ndarray) -> np.ndarray:
        """Virtual pixels `(N, 2)` -> the source pixels of the same rays `(N, 2)`, NaN where the source does not
        see them."""
        return self._project(self.rays(uv), R_S_V)

    def maps(self, R_S_V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`cv2.remap` maps `(map_x, map_y)`, each `(H, W)` float32: the source pixel to sample for each virtual
        pixel, `OUTSIDE` where the source does not see it."""
        uv_S = self._project(self._grid_rays, R_S_V)
        uv_S[np.isnan(uv_S[:, 0])] = OUTSIDE
        maps = uv_S.astype(np.float32).reshape(self.virtual.height, self.virtual.width, 2)
        return maps[..., 0], maps[..., 1]

    def _project(self, rays_V: np.ndarray, R_S_V: np.ndarray) -> np.ndarray:
        rays_S = rays_V @ np.asarray(R_S_V, dtype=float).T
        z = rays_S[:, 2]
        with np.errstate(invalid="ignore", divide="ignore"):
            r2 = (rays_S[:, 0] ** 2 + rays_S[:, 1] ** 2) / z**2
        # beyond the widest ray the image holds, radtan can fold back into the image: not seen
        seen = (z > 0) & (r2 <= self._r2_max)
        uv_S = np.full((len(rays_S), 2), np.nan)
        uv_S[seen] = self.source.project(rays_S[seen])
        return uv_S


def _widest_ray_r2(camera: CameraModel) -> float:
    """The squared normalised radius of the widest ray that lands on the image border."""
    w, h = camera.width - 1.0, camera.height - 1.0
    t = np.linspace(0.0, 1.0, 64)
    zero, one = np.zeros_like(t), np.ones_like(t)
    border = np.vstack(
        [np.column_stack([t * w, zero]), np.column_stack([t * w, h * one])]
        + [np.column_stack([zero, t * h]), np.column_stack([w * one, t * h])]
    )
    xy = camera.undistort_points(border)
    return float(np.nanmax((xy**2).sum(axis=1)))


def outside_share(map_x: np.ndarray, map_y: np.ndarray, source: CameraModel) -> float:
    """The share of virtual pixels whose source pixel lies outside the source image (filled black)."""
    inside = (map_x >= 0) & (map_x <= source.width - 1) & (map_y >= 0) & (map_y <= source.height - 1)
    return float(1.0 - inside.mean())


def R_S_V_at(rig: SourceRig, traj: BodyTrajectory, t_s: np.ndarray) -> np.ndarray:
    """The rotations from the virtual camera at times `t_s (N,)` to the source camera at its first frame
    `(N, 3, 3)`."""
    R_W_V = traj.sample(np.atleast_1d(t_s)).R_W_B @ rig.T_B_C[:3, :3]
    return np.einsum("ji,njk->nik", rig.R_W_S, R_W_V)


def source_views(rig: SourceRig, traj: BodyTrajectory, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For virtual frames `k = 0, 1, ...` at times `t_s (N,)`: the source frame each shows (`pingpong`) `(N,)` and
    the rotation from the virtual camera to that frame's camera `(N, 3, 3)`, the source's own turn included."""
    frames = np.array([pingpong(k, len(rig.image_paths)) for k in range(len(t_s))], dtype=int)
    return frames, rig.R_Sj_S0[frames] @ R_S_V_at(rig, traj, t_s)


def pingpong(k: int, n: int) -> int:
    """The source frame shown at virtual frame `k`: 0, 1, ..., n-1, n-2, ..., 1, 0, 1, ... over `n` frames."""
    period = 2 * (n - 1)
    i = k % period
    return i if i < n else period - i


def rotation_trajectory(
    rig: SourceRig, style: str, duration_s: float, seed: int, static_start_s: float
) -> RotationOnlyTrajectory:
    """`hard_motion`'s rotation-only trajectory about the source camera's centre, zero pan at its mean pose, its
    angles scaled by `AMPLITUDE`."""
    return make_rotation_trajectory(
        style, duration_s, seed, rig.T_B_C[:3, 3], static_start_s, c_W=rig.c_W, R_W_B0=rig.R_W_B0, amplitude=AMPLITUDE
    )


def generate_warped_rotation(
    source: Path,
    out_dir: Path,
    duration_s: float,
    seed: int,
    style: str = "rotation",
    static_start_s: float = 1.5,
    progress: bool = True,
) -> Path:
    """Write rotation-only footage made from the real recording `source` under `out_dir` and return `out_dir`.

    Args:
        source: an EuRoC/ASL folder (holding `mav0/`) with cam0, imu0 and ground truth, of a standing body
            (its camera centre the mean over the excerpt, its own turn measured from its images: `read_source`).
        out_dir: where `mav0/` and `groundtruth.txt` go.
        duration_s: length in seconds; frames at the source's camera rate.
        seed: seeds the motion and the IMU noise and biases.
        style: `hard_motion`'s "rotation" or "pan".
        static_start_s: the camera holds still this long first.
        progress: show a progress bar.
    """
    rig = read_source(Path(source))
    traj = rotation_trajectory(rig, style, duration_s, seed, static_start_s)
    imu = simulate_imu(traj, rig.imu_noise, seed, t0_ns=rig.t0_ns)
    mav0 = Path(out_dir) / "mav0"
    write_imu_and_groundtruth(mav0, traj, imu, SynthConfig(imu_noise=rig.imu_noise, t0_ns=rig.t0_ns))
    t_ns = camera_stamps_ns(duration_s, rig.rate_hz, rig.t0_ns)
    t_s = (t_ns - rig.t0_ns) * 1e-9
    write_tum_exact(Path(out_dir) / "groundtruth.txt", t_ns, traj.sample(t_s).T_W_B())
    warp = RotationWarp(virtual_camera(rig.camera), rig.camera)
    cam_dir = mav0 / "cam0"
    (cam_dir / "data").mkdir(parents=True, exist_ok=True)
    sensor = CameraSensor(warp.virtual, rig.T_B_C, rig.rate_hz, name="cam0")
    write_euroc_camera_yaml(cam_dir / "sensor.yaml", sensor, comment="mdvio rotation-only view of real cam0")
    write_camera_csv(cam_dir, t_ns)
    shown, R_Sj_V = source_views(rig, traj, t_s)
    for k in tqdm(range(len(t_ns)), desc="warped rotation", unit="frame", disable=not progress):
        image = _load(rig.image_paths[shown[k]])
        map_x, map_y = warp.maps(R_Sj_V[k])
        warped = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        write_png(cam_dir / "data" / f"{int(t_ns[k])}.png", warped)
    return Path(out_dir)
