"""Render the synthetic world from a moving camera: gray image, motion-attribute and Cityscapes labels, the truth of
motion (`moving_now`), depth.

Each quad is clipped against the near plane in the camera frame, projected, and its texture warped with the
texture -> image homography (`cv2.warpPerspective`, only inside the quad's bounding box). A z-buffer keeps the
nearest surface; for a plane, 1/z is affine in the pixel coordinates, so it is computed exactly per pixel.
The ideal pinhole image is rendered on a canvas large enough for the distorted field of view and then resampled
through the camera's distortion with a precomputed `cv2.remap` map. `moving_now` is drawn in the same pass as the
labels (one flag per quad, `World.moving_now`), so its occlusion is the labels'.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mdvio.calib.camera import CameraModel
from mdvio.classes import VOID
from mdvio.datasets.labelled.motion_labels import MOTION_LUT
from mdvio.datasets.synthetic import textures
from mdvio.datasets.synthetic.motion import BodyTrajectory
from mdvio.datasets.synthetic.vec3 import cross3
from mdvio.datasets.synthetic.world import SKY, Quad, World
from mdvio.errors import MdvioError

NEAR_M = 0.05
FAR_M = 150.0
_CANVAS_MARGIN_PX = 2


@dataclass
class RenderedFrame:
    """One rendered view, all `(H, W)`: `gray` uint8, `label_ids` uint8 Cityscapes labelIds, `motion_labels` uint8
    (0 unstable, 1 moving, 2 static, 255 void), `depth` float32 z in metres (inf where sky), `T_W_C` (4x4), and
    `moving_now` uint8: 1 where the surface seen moves at `t_s` (`Mover.moves_at`), 0 elsewhere, 255 where
    `motion_labels` is void."""

    t_s: float
    gray: np.ndarray
    label_ids: np.ndarray
    motion_labels: np.ndarray
    depth: np.ndarray
    T_W_C: np.ndarray
    moving_now: np.ndarray


def _clip_near(points_C: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman clip of a convex polygon `(k, 3)` against z >= NEAR_M."""
    out = []
    n = len(points_C)
    for i in range(n):
        a, b = points_C[i], points_C[(i + 1) % n]
        a_in, b_in = a[2] >= NEAR_M, b[2] >= NEAR_M
        if a_in:
            out.append(a)
        if a_in != b_in:
            s = (NEAR_M - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out)


def _texture_to_plane(quad: Quad, texture: np.ndarray) -> np.ndarray:
    """`(4, 3)` matrix taking homogeneous texture pixels to homogeneous points of the quad's frame."""
    h, w = texture.shape
    c = quad.corners
    e1 = c[1] - c[0]
    e1 /= np.linalg.norm(e1)
    normal = cross3(c[1] - c[0], c[3] - c[0])
    e2 = cross3(normal / np.linalg.norm(normal), e1)
    plane_2d = np.stack([(c - c[0]) @ e1, (c - c[0]) @ e2], axis=1).astype(np.float32)
    tex_px = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]], np.float32)
    G_inv = cv2.getPerspectiveTransform(tex_px, plane_2d).astype(float)  # texture -> plane 2-D
    basis = np.zeros((4, 3))
    basis[:3, 0], basis[:3, 1], basis[:3, 2], basis[3, 2] = e1, e2, c[0], 1.0
    return basis @ G_inv


class SyntheticScene:
    """A world seen by one camera mounted at `T_B_C` on a body moving along `trajectory`.

    `camera` gives the intrinsics and distortion of the output images; `distort=False` renders the ideal pinhole
    image with the same `K` (its normalised coordinates are then the pixel's undistorted ones).
    """

    def __init__(
        self,
        world: World,
        camera: CameraModel,
        T_B_C: np.ndarray,
        trajectory: BodyTrajectory | None = None,
        distort: bool = True,
    ) -> None:
        self.world, self.camera, self.T_B_C, self.trajectory = world, camera, np.asarray(T_B_C, float), trajectory
        self.distort = distort and bool(np.any(camera.dist != 0))
        self._setup_canvas()
        self._sky_base = textures.sky(
            np.random.default_rng([world.seed, 2]), self._canvas_w * 2, self._canvas_h, world.cloudy_sky
        )

    def _setup_canvas(self) -> None:
        """The ideal-pinhole canvas (focal lengths of `camera`) and the remap from output pixels into it."""
        cam = self.camera
        if not self.distort:
            self._K_canvas = cam.K
            self._canvas_w, self._canvas_h, self._map = cam.width, cam.height, None
            return
        u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
        xy = cam.undistort_points(np.column_stack([u.ravel(), v.ravel()]))
        u_c, v_c = cam.fx * xy[:, 0], cam.fy * xy[:, 1]
        u0 = np.floor(np.nanmin(u_c)) - _CANVAS_MARGIN_PX
        v0 = np.floor(np.nanmin(v_c)) - _CANVAS_MARGIN_PX
        self._canvas_w = int(np.ceil(np.nanmax(u_c) - u0)) + _CANVAS_MARGIN_PX + 1
        self._canvas_h = int(np.ceil(np.nanmax(v_c) - v0)) + _CANVAS_MARGIN_PX + 1
        self._K_canvas = np.array([[cam.fx, 0.0, -u0], [0.0, cam.fy, -v0], [0.0, 0.0, 1.0]])
        map_x = (u_c - u0).reshape(cam.height, cam.width).astype(np.float32)
        map_y = (v_c - v0).reshape(cam.height, cam.width).astype(np.float32)
        self._map = (map_x, map_y)

    def T_W_C(self, t_s: float) -> np.ndarray:
        """The camera pose at time `t_s` (needs a trajectory)."""
        if self.trajectory is None:
            raise MdvioError("this scene has no trajectory: pass the camera pose T_W_C")
        return self.trajectory.T_W_B(t_s) @ self.T_B_C

    def render(self, t_s: float, T_W_C: np.ndarray | None = None) -> RenderedFrame:
        """Render the view at time `t_s` (movers and unstable textures at that time) from `T_W_C`
        (default: the trajectory's camera pose at `t_s`)."""
        T_W_C = self.T_W_C(t_s) if T_W_C is None else np.asarray(T_W_C, float)
        frame_rng = np.random.default_rng([self.world.seed, 3, int(round(t_s * 1e6))])
        gray, label, inv_z, moving = self._render_canvas(t_s, T_W_C, frame_rng)
        if self._map is not None:
            gray = cv2.remap(gray, *self._map, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            label = cv2.remap(label, *self._map, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
            inv_z = cv2.remap(inv_z, *self._map, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
            moving = cv2.remap(moving, *self._map, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        with np.errstate(divide="ignore"):
            depth = np.where(inv_z > 0, 1.0 / inv_z, np.inf).astype(np.float32)
        motion_labels = MOTION_LUT[label]
        moving[motion_labels == VOID] = VOID
        return RenderedFrame(t_s, gray, label, motion_labels, depth, T_W_C, moving)

    def _render_canvas(self, t_s: float, T_W_C: np.ndarray, frame_rng: np.random.Generator):
        h, w = self._canvas_h, self._canvas_w
        shift = int(frame_rng.integers(0, w))  # the sky drifts: a different crop every frame
        gray = (
            np.ascontiguousarray(self._sky_base[:, shift : shift + w])
            if self.world.cloudy_sky
            else self._sky_base[:, :w].copy()
        )
        if gray.shape[1] < w:
            gray = np.ascontiguousarray(np.roll(self._sky_base, -shift, axis=1)[:, :w])
        label = np.full((h, w), SKY, np.uint8)
        inv_z = np.zeros((h, w), np.float32)
        moving = np.zeros((h, w), np.uint8)
        T_C_W = np.linalg.inv(T_W_C)
        quads = self.world.quads_at(t_s, T_W_C[:3, 3])
        moves = self.world.moving_now(t_s)
        corners_C = np.stack([q.corners for q in quads]) @ T_C_W[:3, :3].T + T_C_W[:3, 3]
        for idx in np.flatnonzero(self._maybe_visible(corners_C)):
            quad = quads[idx]
            texture = quad.variants[int(frame_rng.integers(len(quad.variants)))] if quad.variants else quad.texture
            self._draw_quad(quad, texture, corners_C[idx], T_C_W, gray, label, inv_z, moving, bool(moves[idx]))
        return gray, label, inv_z, moving

    def _maybe_visible(self, corners_C: np.ndarray) -> np.ndarray:
        """`(M,)` bool: not entirely behind the near plane, beyond the far plane, or outside one frustum side."""
        z = corners_C[..., 2]
        K = self._K_canvas
        # Side planes of the canvas frustum: u >= -0.5 <=> fx x + (cx + 0.5) z >= 0, etc.
        left = K[0, 0] * corners_C[..., 0] + (K[0, 2] + 0.5) * z
        right = (self._canvas_w - 0.5 - K[0, 2]) * z - K[0, 0] * corners_C[..., 0]
        top = K[1, 1] * corners_C[..., 1] + (K[1, 2] + 0.5) * z
        bottom = (self._canvas_h - 0.5 - K[1, 2]) * z - K[1, 1] * corners_C[..., 1]
        outside = [(z < NEAR_M), (z > FAR_M), (left < 0), (right < 0), (top < 0), (bottom < 0)]
        return ~np.any([np.all(o, axis=1) for o in outside], axis=0)

    def _draw_quad(self, quad, texture, corners_C, T_C_W, gray, label, inv_z, moving, moves: bool) -> None:
        """Composite one quad into the canvas buffers where it is nearer than what is there (`moving` gets
        `moves`)."""
        poly_C = _clip_near(corners_C)
        if len(poly_C) < 3:
            return
        K = self._K_canvas
        uv = (poly_C @ K.T)[:, :2] / poly_C[:, 2:3]
        x0, y0 = max(int(np.floor(uv[:, 0].min())), 0), max(int(np.floor(uv[:, 1].min())), 0)
        x1 = min(int(np.ceil(uv[:, 0].max())) + 1, self._canvas_w)
        y1 = min(int(np.ceil(uv[:, 1].max())) + 1, self._canvas_h)
        if x1 <= x0 or y1 <= y0:
            return
        bw, bh = x1 - x0, y1 - y0
        mask = np.zeros((bh, bw), np.uint8)
        cv2.fillConvexPoly(mask, np.round((uv - [x0, y0]) * 16).astype(np.int32), 1, cv2.LINE_8, 4)
        # 1/z of the plane n.X = d (camera frame) at pixel (u, v) is n . K^-1 (u, v, 1) / d.
        normal = cross3(corners_C[1] - corners_C[0], corners_C[3] - corners_C[0])
        d = normal @ corners_C[0]
        if abs(d) < 1e-9:
            return  # seen edge-on
        coef = (np.linalg.inv(K).T @ normal) / d
        us = np.arange(x0, x1, dtype=np.float32)
        vs = np.arange(y0, y1, dtype=np.float32)
        quad_inv_z = (coef[0] * us)[None, :] + (coef[1] * vs + coef[2])[:, None]
        nearer = (mask > 0) & (quad_inv_z > inv_z[y0:y1, x0:x1])
        if not nearer.any():
            return
        T_C_W_34 = T_C_W[:3, :]
        H = K @ T_C_W_34 @ _texture_to_plane(quad, texture)  # texture pixel -> image pixel
        H = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], float) @ H
        warped = cv2.warpPerspective(texture, H, (bw, bh), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        np.copyto(gray[y0:y1, x0:x1], warped, where=nearer)
        label[y0:y1, x0:x1][nearer] = quad.label_id
        moving[y0:y1, x0:x1][nearer] = moves
        np.copyto(inv_z[y0:y1, x0:x1], quad_inv_z.astype(np.float32), where=nearer)

    def points_W(self, frame: RenderedFrame, uv: np.ndarray) -> np.ndarray:
        """The true world point `(N, 3)` seen at output pixels `uv (N, 2)` (NaN where sky), from the depth map
        at the nearest pixel and the pixel's exact ray."""
        uv = np.asarray(uv, float).reshape(-1, 2)
        cols = np.clip(np.round(uv[:, 0]).astype(int), 0, self.camera.width - 1)
        rows = np.clip(np.round(uv[:, 1]).astype(int), 0, self.camera.height - 1)
        z = frame.depth[rows, cols].astype(float)
        xy = (
            self.camera.undistort_points(uv)
            if self.distort
            else (uv - self.camera.K[:2, 2]) / [self.camera.fx, self.camera.fy]
        )
        p_C = np.column_stack([xy * z[:, None], z])
        p_C[~np.isfinite(z)] = np.nan
        return p_C @ frame.T_W_C[:3, :3].T + frame.T_W_C[:3, 3]
