"""Labelled frames and view pairs rendered in-process from the synthetic street (datasets.synthetic).

A sequence is named by its world preset, seed and motion style; its frames are rendered with the EuRoC cam0
model (distortion included), as `vio synth` writes them, then resized by the network's input scale exactly as
`frontend.classifiers.MDNetClassifier` resizes live images.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.calib.camera import CameraModel, make_camera
from mdvio.calib.euroc_defaults import EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION, EUROC_T_B_C0
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.scene import RenderedFrame, SyntheticScene
from mdvio.datasets.synthetic.world import make_world


@dataclass(frozen=True)
class SequenceSpec:
    """One synthetic sequence: world preset ("static", "dynamic", "loop"), seed, motion style, length (s)."""

    world: str
    seed: int
    style: str = "handheld"
    duration_s: float = 20.0


def euroc_camera() -> CameraModel:
    """The EuRoC cam0 model (752x480, radtan) the synthetic sequences use."""
    return make_camera("radtan", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)


def make_scene(spec: SequenceSpec) -> SyntheticScene:
    """The renderer for `spec` (world + trajectory of the same seed)."""
    trajectory = make_trajectory(spec.style, spec.duration_s, spec.seed)
    return SyntheticScene(make_world(spec.world, spec.seed), euroc_camera(), EUROC_T_B_C0, trajectory)


def resize_pair(gray: np.ndarray, labels: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Resize an image (area/linear, as the classifier) and its labels (nearest) by `scale`."""
    if scale == 1.0:
        return gray, labels
    size = (max(1, round(gray.shape[1] * scale)), max(1, round(gray.shape[0] * scale)))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    return cv2.resize(gray, size, interpolation=interp), cv2.resize(labels, size, interpolation=cv2.INTER_NEAREST)


def frame_times(spec: SequenceSpec, n_frames: int) -> np.ndarray:
    """`n_frames` render times spread over the sequence (s), skipping its first and last 5 %."""
    return np.linspace(0.05 * spec.duration_s, 0.95 * spec.duration_s, n_frames)


def render_labelled(spec: SequenceSpec, n_frames: int, scale: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """`n_frames` `(gray (H, W) uint8, motion labels (H, W) uint8)` of the sequence, resized by `scale`."""
    scene = make_scene(spec)
    out = []
    for t_s in frame_times(spec, n_frames):
        frame = scene.render(float(t_s))
        out.append(resize_pair(frame.gray, frame.motion_labels, scale))
    return out


def perturbed_pose(rng: np.random.Generator, T_W_C: np.ndarray, max_rot_deg: float, max_trans_m: float) -> np.ndarray:
    """`T_W_C` moved by a random rotation (uniform axis, angle <= max_rot_deg) and translation (camera frame)."""
    axis = rng.standard_normal(3)
    angle = np.deg2rad(rng.uniform(0.3, 1.0) * max_rot_deg)
    T_C_C2 = np.eye(4)
    T_C_C2[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()
    # forward/back motion changes scale; sideways motion changes viewpoint
    T_C_C2[:3, 3] = rng.uniform(-1.0, 1.0, 3) * max_trans_m * np.array([1.0, 0.5, 2.0])
    return T_W_C @ T_C_C2


def render_view_pair(
    scene: SyntheticScene, t_s: float, rng: np.random.Generator, max_rot_deg: float, max_trans_m: float
) -> tuple[RenderedFrame, RenderedFrame]:
    """The trajectory's view at `t_s` and a second view from a perturbed pose at the same instant, so movers
    and unstable textures are frozen and every surface point corresponds exactly through depth and pose."""
    frame_a = scene.render(t_s)
    frame_b = scene.render(t_s, perturbed_pose(rng, frame_a.T_W_C, max_rot_deg, max_trans_m))
    return frame_a, frame_b


def correspondences(
    scene: SyntheticScene, frame_a: RenderedFrame, frame_b: RenderedFrame, uv_a: np.ndarray, border_px: float
) -> tuple[np.ndarray, np.ndarray]:
    """True matches of pixels `uv_a (N, 2)` of view a in view b: `(uv_a, uv_b)` of the points that are
    in front of b, inside its image by `border_px`, and not occluded there (depth agrees within 2 %)."""
    p_W = scene.points_W(frame_a, uv_a)
    T_C_W = np.linalg.inv(frame_b.T_W_C)
    p_C = p_W @ T_C_W[:3, :3].T + T_C_W[:3, 3]
    ok = np.isfinite(p_C).all(axis=1) & (p_C[:, 2] > 0.3)
    uv_b = np.full_like(uv_a, np.nan, dtype=float)
    uv_b[ok] = scene.camera.project(p_C[ok])
    ok &= np.isfinite(uv_b).all(axis=1)
    ok[ok] = scene.camera.in_image(uv_b[ok], border_px)
    cols = np.clip(np.round(uv_b[ok, 0]).astype(int), 0, scene.camera.width - 1)
    rows = np.clip(np.round(uv_b[ok, 1]).astype(int), 0, scene.camera.height - 1)
    seen = frame_b.depth[rows, cols]
    ok[ok] = np.abs(seen - p_C[ok, 2]) < 0.02 * p_C[ok, 2]
    return uv_a[ok], uv_b[ok]
