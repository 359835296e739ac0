"""The synthetic 3-D street: a ring road around a city block, built from textured planar quads.

Static: road, sidewalks, building façades, walls, poles and signs. Unstable: trees (foliage that changes every
frame) and the sky background. Moving: cars and buses driving the lanes, pedestrians on the sidewalks and crossing,
and parked cars that never move but are labelled moving (long-term movers); in the dynamic preset also a
stop-and-go queue and crowds walking the camera's way at walking pace (slow, coherent motion, the kind that drags
a pose estimate). The hard preset makes appearance wrong both ways: dense rows of parked cars and people standing
still (class moving, never moving), and movers labelled building (class static) that move: billboard trucks with
façade sides and advertising columns turning in place. `Mover.moves_at` is the truth of motion the renderer writes
beside the class labels (`moving_now`). Geometry follows the ring of `datasets/synthetic/motion.py`, so every
trajectory stays on the road. Label ids are Cityscapes `labelIds`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from mdvio.datasets.synthetic import textures
from mdvio.datasets.synthetic.motion import RING_MEAN_RADIUS, RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y
from mdvio.datasets.synthetic.vec3 import cross3
from mdvio.errors import MdvioError

# Cityscapes label ids the generator renders.
ROAD, SIDEWALK, BUILDING, WALL, POLE, TRAFFIC_SIGN, VEGETATION, SKY, PERSON, CAR, BUS = (
    7,
    8,
    11,
    12,
    17,
    20,
    21,
    23,
    24,
    26,
    28,
)

ROAD_HALF_WIDTH_M = 4.0
FACADE_OFFSET_M = 7.0  # sidewalk from the road edge to the façades
LANE_OFFSET_M = 2.1
N_SEGMENTS = 48
PRESETS = ("static", "dynamic", "loop", "quiet", "canyon", "hard")
FREE_FLOW_DENSITY = {"loop": 0.6, "quiet": 0.1}  # of `_movers`' traffic: loop lighter than dynamic, quiet sparse
FACADE_HEIGHT_M = (8.0, 16.0)
LOW_WALL_SHARE = 0.18  # of the façade segments: a low wall with a tree in front
# Façades this tall hide the sky beyond the first bend (the camera sees ~28 deg up), so the sky is as rare as the
# paper's unstable class (`bench/train_reweight_ablation.py --worlds canyon` reports the class shares).
CANYON_FACADE_HEIGHT_M = (16.0, 30.0)

# The dynamic preset's slow, coherent movers (see `_traffic_jam`, `_walking_crowds`).
JAM_SPEED_MPS = (1.3, 2.2)  # mean speed of the queue
JAM_GAP_M = (3.0, 7.0)  # bumper to bumper
JAM_KINDS = (0.5, 0.35, 0.15)  # car, van, bus
JAM_OFFSET_M = 2.7  # inward of the centre line: the inner lane's inner half, a little away from the camera
JAM_SURGE = 0.7  # stop-and-go: speed between 0.3x and 1.7x the mean
CROWD_GROUPS = 20  # around the ring, about one every 8 m
CROWD_SIZE = (12, 22)  # people per group, [lo, hi)
CROWD_SPREAD_M = (4.0, 9.0)  # along the ring
CROWD_WIDTH_M = 2.0  # across
CROWD_SPEED_MPS = (0.7, 1.3)  # mean pace; the hand-held camera walks about 1.3 m/s, so it slowly overtakes
CROWD_SURGE = 0.2  # pace between 0.8x and 1.2x the mean
CROWD_DRIFT_OMEGA = (0.15, 0.35)  # rad/s of the sideways drift: up to about 0.5 m/s across the road
CROWD_CORRIDOR_M = 1.6  # kept free around the centre line: hand-held paths stray up to 1 m, a person is 0.65 m wide
CROWD_RIGHT_SHARE = 0.85

# What counts as moving at an instant (`Mover.moves_at`, the `moving_now` labels): a surface point faster than this.
MOVING_NOW_MPS = 0.05

# The hard preset (see `_hard_street`): appearance is wrong both ways.
HARD_WALL_SHARE = 0.06  # fewer low walls with a tree in front: trees would break the parking rows
HARD_TRAFFIC_DENSITY = 0.6  # of `_movers`' free traffic, walkers and crossing groups: moderate
HARD_JAM_SPEED_MPS = (1.0, 1.6)  # the queue's mean speed: about the hand-held camera's walking pace
HARD_JAM_SURGE = 1.0  # speed between 0 and 2x the mean: the queue really stops, briefly, once a cycle
HARD_TRUCK_EVERY = 3  # every 3rd vehicle of the queue is a billboard truck
HARD_ONCOMING_TRUCKS = 2  # billboard trucks in the outer lane, oncoming
HARD_ONCOMING_SPEED_MPS = (5.0, 8.0)
HARD_TRUCK_LENGTH_M = (7.0, 9.0)
HARD_TRUCK_HEIGHT_M = (3.3, 3.8)
HARD_PARKED_OFFSET_M = ROAD_HALF_WIDTH_M + 0.95  # parked on the sidewalk's edge, clear of the lanes and the queue
HARD_PARKED_GAP_M = (0.5, 1.5)  # bumper to bumper
HARD_PARKED_KINDS = (0.8, 0.14, 0.06)  # car, van, bus
HARD_CLEARANCE_M = 0.3  # kept between a parked vehicle and a pole, tree, column or bus stop
HARD_COLUMNS = 6  # advertising columns round the ring, alternating sides
HARD_COLUMN_OFFSET_M = ROAD_HALF_WIDTH_M + 1.3
HARD_COLUMN_RADIUS_M = (0.5, 0.65)
HARD_COLUMN_HEIGHT_M = (2.6, 3.2)
HARD_COLUMN_FACES = 12
HARD_COLUMN_SPIN = (0.5, 1.0)  # rad/s, either way
HARD_BUS_STOPS = 6  # round the ring, random sides: a gap in the parking row and people waiting
HARD_BUS_STOP_PEOPLE = (2, 6)  # [lo, hi)
HARD_BUS_STOP_HALF_M = 1.8  # half the gap the stop leaves in the parking row
HARD_STANDING = 16  # people standing alone behind the parking rows
HARD_STANDING_OFFSET_M = (FACADE_OFFSET_M - 0.75, FACADE_OFFSET_M - 0.5)  # behind a parked bus even


@dataclass
class Quad:
    """A planar convex quadrilateral, `corners (4, 3)` in its frame (world, or the mover's), textured so that
    corners 0, 1, 2, 3 map to the texture's top-left, top-right, bottom-right, bottom-left. `variants` (unstable
    surfaces) are alternative textures, one chosen per frame."""

    corners: np.ndarray
    texture: np.ndarray
    label_id: int
    variants: tuple[np.ndarray, ...] = ()


@dataclass
class Mover:
    """Quads moving rigidly along the ring: ring angle `theta0 + theta_rate t + surge_rad sin(surge_omega t +
    surge_phase)` (the surge makes stop-and-go traffic), lateral offset `offset_m + sway_m sin(sway_omega t +
    sway_phase)`, facing along the ring (backwards when `reverse`). A `billboard` turns about the vertical to face
    the camera (pedestrians). `spin_rate` (rad/s) turns the mover about its own vertical axis, from `spin_phase`
    (an advertising column turning in place)."""

    quads: list[Quad]
    theta0: float
    theta_rate: float = 0.0
    offset_m: float = 0.0
    sway_m: float = 0.0
    sway_omega: float = 0.0
    sway_phase: float = 0.0
    reverse: bool = False
    billboard: bool = False
    surge_rad: float = 0.0
    surge_omega: float = 0.0
    surge_phase: float = 0.0
    group: str = ""  # what the mover belongs to ("jam", "crowd", ...; "" for the free traffic and walkers)
    spin_rate: float = 0.0
    spin_phase: float = 0.0

    def theta(self, t_s: float) -> float:
        """The ring angle at time `t_s`."""
        theta = self.theta0 + self.theta_rate * t_s
        if self.surge_rad:  # skipped when zero, so movers without a surge keep their exact floats
            theta += self.surge_rad * np.sin(self.surge_omega * t_s + self.surge_phase)
        return theta

    def _ring_pose(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The origin's position and the ring tangent there at time `t_s`."""
        offset = self.offset_m + self.sway_m * np.sin(self.sway_omega * t_s + self.sway_phase)
        return ring_point(self.theta(t_s), offset)

    def pose(self, t_s: float, camera_center_W: np.ndarray) -> np.ndarray:
        """`T_W_O` (4x4) at time `t_s`."""
        position, tangent = self._ring_pose(t_s)
        forward = -tangent if self.reverse else tangent
        if self.billboard:
            to_camera = camera_center_W[:2] - position[:2]
            if np.linalg.norm(to_camera) > 1e-6:
                forward = np.array([*to_camera / np.linalg.norm(to_camera), 0.0])
        if self.spin_rate or self.spin_phase:  # skipped when zero, so movers that do not spin keep their floats
            angle = self.spin_phase + self.spin_rate * t_s
            c, s = np.cos(angle), np.sin(angle)
            forward = np.array([c * forward[0] - s * forward[1], s * forward[0] + c * forward[1], 0.0])
        T = np.eye(4)
        T[:3, 0] = forward
        T[:3, 1] = cross3([0.0, 0.0, 1.0], forward)
        T[:3, 2] = (0.0, 0.0, 1.0)
        T[:3, 3] = position
        return T

    def speed(self, t_s: float) -> float:
        """The world speed (m/s) of the mover's origin at `t_s` (`mover_speeds`)."""
        return float(mover_speeds([self], t_s)[0])

    def moves_at(self, t_s: float) -> bool:
        """Whether the mover's surface moves at `t_s` (`movers_moving`)."""
        return bool(movers_moving([self], t_s)[0])


def mover_speeds(movers: list[Mover], t_s: float, dt_s: float = 1e-3) -> np.ndarray:
    """`(N,)` world speeds (m/s) of the movers' origins at `t_s`, by a central difference of their ring positions
    (vectorised over the movers: every frame asks for all of them)."""
    if not movers:
        return np.zeros(0)
    p = np.array([[m.theta0, m.theta_rate, m.surge_rad, m.surge_omega, m.surge_phase] for m in movers], float).T
    q = np.array([[m.offset_m, m.sway_m, m.sway_omega, m.sway_phase] for m in movers], float).T
    a, b = RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y
    points = []
    for t in (t_s + dt_s, t_s - dt_s):
        theta = p[0] + p[1] * t + p[2] * np.sin(p[3] * t + p[4])
        offset = q[0] + q[1] * np.sin(q[2] * t + q[3])
        c, s = np.cos(theta), np.sin(theta)
        tx, ty = -a * s, b * c
        norm = np.hypot(tx, ty)
        points.append(np.column_stack([a * c + offset * ty / norm, b * s - offset * tx / norm]))  # as ring_point
    return np.linalg.norm(points[0] - points[1], axis=1) / (2 * dt_s)


def movers_moving(movers: list[Mover], t_s: float) -> np.ndarray:
    """`(N,)` bool: whether each mover's surface moves at `t_s`: its origin faster than `MOVING_NOW_MPS`, or its
    spin sweeping its outermost corner faster than that. A billboard turning to face the camera is not motion,
    nor is a stop-and-go vehicle at a standstill."""
    moving = mover_speeds(movers, t_s) > MOVING_NOW_MPS
    for k, m in enumerate(movers):
        if m.spin_rate and not moving[k]:
            radius = max(float(np.hypot(q.corners[:, 0], q.corners[:, 1]).max()) for q in m.quads)
            moving[k] = abs(m.spin_rate) * radius > MOVING_NOW_MPS
    return moving


def ring_point(theta: float, offset_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The point `offset_m` outward of the ring centre line at angle `theta` (z = 0) and the unit tangent."""
    a, b = RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y
    c, s = np.cos(theta), np.sin(theta)
    tangent = np.array([-a * s, b * c]) / np.hypot(a * s, b * c)
    normal = np.array([tangent[1], -tangent[0]])  # outward for a counter-clockwise ring
    p = np.array([a * c, b * s]) + offset_m * normal
    return np.array([p[0], p[1], 0.0]), np.array([tangent[0], tangent[1], 0.0])


def vertical_quad(p0: np.ndarray, p1: np.ndarray, z0: float, z1: float, texture, label_id, variants=()) -> Quad:
    """A vertical quad over the ground segment `p0 -> p1` from height `z0` to `z1` (texture upright)."""
    corners = np.array([[*p0[:2], z1], [*p1[:2], z1], [*p1[:2], z0], [*p0[:2], z0]])
    return Quad(corners, texture, label_id, tuple(variants))


def box_quads(length: float, width: float, height: float, side_tex, end_tex, top_tex, label_id) -> list[Quad]:
    """A box on the ground in its own frame (x forward, y left, z up, origin at the footprint centre):
    four sides and the roof."""
    x, y = length / 2, width / 2
    fl, fr, rl, rr = np.array([x, y]), np.array([x, -y]), np.array([-x, y]), np.array([-x, -y])
    roof = np.array([[x, y, height], [x, -y, height], [-x, -y, height], [-x, y, height]])
    return [
        vertical_quad(rl, fl, 0.0, height, side_tex, label_id),
        vertical_quad(fr, rr, 0.0, height, side_tex, label_id),
        vertical_quad(fl, fr, 0.0, height, end_tex, label_id),
        vertical_quad(rr, rl, 0.0, height, end_tex, label_id),
        Quad(roof, top_tex, label_id),
    ]


@dataclass
class World:
    """Static quads, movers, and whether the sky has (frame-to-frame changing) clouds."""

    static_quads: list[Quad]
    movers: list[Mover] = field(default_factory=list)
    cloudy_sky: bool = True
    seed: int = 0

    def add_quad(self, quad: Quad) -> None:
        """Add a static quad (e.g. a test pattern)."""
        self.static_quads.append(quad)

    def quads_at(self, t_s: float, camera_center_W: np.ndarray) -> list[Quad]:
        """Every quad in world coordinates at time `t_s` (movers posed; billboards facing `camera_center_W`)."""
        quads = list(self.static_quads)
        for mover in self.movers:
            T_W_O = mover.pose(t_s, camera_center_W)
            for q in mover.quads:
                quads.append(Quad(q.corners @ T_W_O[:3, :3].T + T_W_O[:3, 3], q.texture, q.label_id, q.variants))
        return quads

    def moving_now(self, t_s: float) -> np.ndarray:
        """`(M,)` bool, one per quad of `quads_at(t_s, ...)` in its order: the quad's surface moves at `t_s`
        (`movers_moving`). Static quads never move; foliage that changes texture does not move either."""
        moving = np.repeat(movers_moving(self.movers, t_s), [len(m.quads) for m in self.movers])
        return np.concatenate([np.zeros(len(self.static_quads), bool), moving])

    def sample_static_points(self, n: int, seed: int) -> np.ndarray:
        """`(n, 3)` random points on static surfaces (not unstable, not moving), area-weighted."""
        from mdvio.classes import STATIC
        from mdvio.datasets.labelled.motion_labels import MOTION_LUT

        quads = [q for q in self.static_quads if MOTION_LUT[q.label_id] == STATIC and not q.variants]
        corners = np.stack([q.corners for q in quads])
        e1, e2, e3 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 0]
        area_a = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)  # triangles (0,1,2) and (0,2,3)
        area_b = 0.5 * np.linalg.norm(np.cross(e2, e3), axis=1)
        areas = np.concatenate([area_a, area_b])
        rng = np.random.default_rng(seed)
        tri = rng.choice(len(areas), size=n, p=areas / areas.sum())
        quad, second = tri % len(quads), tri >= len(quads)
        r1, r2 = rng.random(n), rng.random(n)
        flip = r1 + r2 > 1
        r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
        b = np.where(second[:, None], e3[quad], e1[quad])
        return corners[quad, 0] + r1[:, None] * e2[quad] + r2[:, None] * b


def _ring_segments() -> np.ndarray:
    return np.linspace(0.0, 2.0 * np.pi, N_SEGMENTS + 1)


def _ground(rng: np.random.Generator) -> list[Quad]:
    """Road and both sidewalks, one quad each per ring segment."""
    quads = []
    thetas = _ring_segments()
    bands = [(-ROAD_HALF_WIDTH_M, ROAD_HALF_WIDTH_M, ROAD), (ROAD_HALF_WIDTH_M, FACADE_OFFSET_M, SIDEWALK)]
    bands.append((-FACADE_OFFSET_M, -ROAD_HALF_WIDTH_M, SIDEWALK))
    for t0, t1 in zip(thetas[:-1], thetas[1:], strict=True):
        for d_in, d_out, label in bands:
            corners = np.array([ring_point(t0, d_out)[0], ring_point(t1, d_out)[0], ring_point(t1, d_in)[0]])
            corners = np.vstack([corners, ring_point(t0, d_in)[0]])
            tex = textures.asphalt(rng) if label == ROAD else textures.paving(rng)
            quads.append(Quad(corners, tex, label))
    return quads


def _buildings(
    rng: np.random.Generator, heights_m: tuple[float, float] = FACADE_HEIGHT_M, wall_share: float = LOW_WALL_SHARE
) -> tuple[list[Quad], list[tuple[float, float]]]:
    """Façades on both sides; a `wall_share` of the segments are low walls with a tree spot in front. Returns the
    quads and the (theta, offset) of the tree spots."""
    quads, tree_spots = [], []
    thetas = _ring_segments()
    for side in (-1.0, 1.0):
        height = rng.uniform(*heights_m)
        for t0, t1 in zip(thetas[:-1], thetas[1:], strict=True):
            p0, p1 = ring_point(t0, side * FACADE_OFFSET_M)[0], ring_point(t1, side * FACADE_OFFSET_M)[0]
            if rng.random() < 0.3:
                height = rng.uniform(*heights_m)  # a new building starts
            if rng.random() < wall_share:
                quads.append(vertical_quad(p0, p1, 0.0, rng.uniform(1.5, 3.0), textures.wall(rng), WALL))
                tree_spots.append((0.5 * (t0 + t1), side * (FACADE_OFFSET_M - 1.5)))
            else:
                quads.append(vertical_quad(p0, p1, 0.0, height, textures.facade(rng), BUILDING))
    return quads, tree_spots


def _poles_and_signs(rng: np.random.Generator) -> list[Quad]:
    """Poles at the kerb as two crossed thin quads (visible from any side), a sign on every other pole."""
    quads = []
    for theta in np.arange(0.0, 2 * np.pi, 2 * np.pi / 16) + rng.uniform(0, 0.2):
        side = rng.choice([-1.0, 1.0])
        base, tangent = ring_point(theta, side * (ROAD_HALF_WIDTH_M + 0.6))
        normal = np.cross([0.0, 0.0, 1.0], tangent)
        height = rng.uniform(3.0, 4.5)
        tex = textures.metal(rng)
        for axis in (tangent, normal):
            quads.append(vertical_quad(base - 0.08 * axis, base + 0.08 * axis, 0.0, height, tex, POLE))
        if rng.random() < 0.5:
            quads.append(
                vertical_quad(
                    base - 0.4 * normal, base + 0.4 * normal, height - 0.7, height, textures.sign(rng), TRAFFIC_SIGN
                )
            )
    return quads


def _trees(rng: np.random.Generator, spots: list[tuple[float, float]]) -> list[Quad]:
    """Trees as two crossed foliage quads; their texture changes every frame (unstable)."""
    quads = []
    for theta, offset in spots:
        base, tangent = ring_point(theta, offset)
        normal = np.cross([0.0, 0.0, 1.0], tangent)
        size = rng.uniform(2.0, 3.2)
        variants = tuple(textures.foliage(rng) for _ in range(4))
        for axis in (tangent, normal):
            quads.append(
                vertical_quad(
                    base - size / 2 * axis,
                    base + size / 2 * axis,
                    0.8,
                    0.8 + 1.4 * size,
                    variants[0],
                    VEGETATION,
                    variants,
                )
            )
    return quads


def _vehicle(rng: np.random.Generator, bus: bool) -> list[Quad]:
    if bus:
        length, width, height, label = rng.uniform(10, 12), 2.5, 3.1, BUS
    else:
        length, width, height, label = rng.uniform(3.9, 4.7), 1.8, rng.uniform(1.4, 1.7), CAR
    side = textures.vehicle_side(rng, 256, 96)
    return box_quads(length, width, height, side, textures.vehicle_side(rng, 96, 80), textures.wall(rng, 96, 96), label)


def _jam_vehicle(rng: np.random.Generator, kinds: tuple[float, float, float] = JAM_KINDS) -> list[Quad]:
    """A vehicle of the queue: a car, a van or a bus (shares `kinds`); vans and buses carry adverts on their
    sides."""
    kind = rng.choice(["car", "van", "bus"], p=kinds)
    if kind == "car":
        return _vehicle(rng, bus=False)
    length, height, label = (rng.uniform(5.0, 6.5), 2.6, CAR) if kind == "van" else (rng.uniform(10, 12), 3.1, BUS)
    side = textures.advert(rng, 384, 128)
    end = textures.vehicle_side(rng, 96, 80)
    return box_quads(length, 2.2 if kind == "van" else 2.5, height, side, end, textures.wall(rng, 96, 96), label)


def _pedestrian(rng: np.random.Generator, patterned: bool = False) -> list[Quad]:
    """A person as a vertical billboard in the object's y-z plane (faces +x, turned towards the camera), in
    plain or (`patterned`) patterned clothes."""
    w, h = rng.uniform(0.5, 0.65), rng.uniform(1.6, 1.9)
    corners = np.array([[0.0, w / 2, h], [0.0, -w / 2, h], [0.0, -w / 2, 0.0], [0.0, w / 2, 0.0]])
    texture = textures.patterned_clothing(rng) if patterned else textures.clothing(rng)
    return [Quad(corners, texture, PERSON)]


def _movers(rng: np.random.Generator, density: float, jam: bool = False) -> list[Mover]:
    """Traffic in both lanes (a bus every few cars), parked cars at the kerb, walkers, crossing groups. With `jam`
    the inner lane and its kerb are left free for `_traffic_jam` (the draws are the same either way, so the other
    movers do not change)."""
    movers = []
    mean_radius = np.hypot(RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y) / np.sqrt(2)
    for lane in (-1.0, 1.0):
        n_vehicles = int(round(6 * density))
        for k, theta in enumerate(np.linspace(0, 2 * np.pi, n_vehicles, endpoint=False) + rng.uniform(0, 1)):
            speed = rng.uniform(5.0, 9.0)
            reverse = lane > 0  # drive on the right: the outer lane runs clockwise
            rate = -speed / mean_radius if reverse else speed / mean_radius
            vehicle = Mover(_vehicle(rng, bus=k % 3 == 0), theta, rate, lane * LANE_OFFSET_M, reverse=reverse)
            if not (jam and lane < 0):
                movers.append(vehicle)
    for _ in range(int(round(8 * density))):
        side = rng.choice([-1.0, 1.0])
        parked = Mover(_vehicle(rng, bus=False), rng.uniform(0, 2 * np.pi), 0.0, side * (ROAD_HALF_WIDTH_M - 1.0))
        if not (jam and side < 0):  # a parked car at the inner kerb would overlap the queue
            movers.append(parked)
    for _ in range(int(round(24 * density))):
        side = rng.choice([-1.0, 1.0])
        rate = rng.choice([-1.0, 1.0]) * rng.uniform(1.0, 1.6) / mean_radius
        offset = side * rng.uniform(ROAD_HALF_WIDTH_M + 1.0, FACADE_OFFSET_M - 0.6)
        movers.append(Mover(_pedestrian(rng), rng.uniform(0, 2 * np.pi), rate, offset, billboard=True))
    for _ in range(int(round(4 * density))):  # groups crossing the road back and forth
        theta, omega, phase = rng.uniform(0, 2 * np.pi), rng.uniform(0.15, 0.3), rng.uniform(0, 2 * np.pi)
        for _ in range(int(rng.integers(3, 6))):
            movers.append(
                Mover(
                    _pedestrian(rng),
                    theta + rng.uniform(-0.03, 0.03),
                    offset_m=rng.uniform(-0.5, 0.5),
                    sway_m=ROAD_HALF_WIDTH_M + 1.0,
                    sway_omega=omega,
                    sway_phase=phase + rng.uniform(-0.2, 0.2),
                    billboard=True,
                )
            )
    return movers


_Length = TypeVar("_Length", float, np.ndarray)


def _ring_length_rad(length_m: _Length, inward_m: float = 0.0) -> _Length:
    """A ring-angle span that is at least `length_m` of arc everywhere on the line `inward_m` inside the centre
    line. The arc per radian is smallest at the ends of the ellipse's long axis: `b` on the centre line, less the
    offset times the curvature there, `a / b^2`."""
    a, b = RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y
    return length_m / (b - inward_m * a / b)


def _traffic_jam(
    rng: np.random.Generator,
    speed_mps: tuple[float, float] = JAM_SPEED_MPS,
    surge: float = JAM_SURGE,
    truck_every: int = 0,
) -> list[Mover]:
    """A stop-and-go queue of cars, vans and buses in the inner lane, driving the camera's way
    (counter-clockwise, like the ring trajectories) at about walking pace, all the way round the ring. Its mean
    speed is drawn from `speed_mps`, its speed swings between (1 -+ `surge`) x the mean; with `truck_every` every
    so many vehicle is a billboard truck (the hard preset; the defaults draw exactly what they always drew).

    Why: fast traffic is inconsistent with the ego-motion and RANSAC rejects it anyway; a queue crawling beside a
    walking camera moves almost like the street itself and covers a side of the image for seconds. Every vehicle
    has the queue's mean rate plus a surge: a stop-and-go wave that runs once round the queue, so neighbours are
    only slightly out of phase and never touch, and no vehicle ever reverses.
    """
    vehicles: list[list[Quad]] = []
    lengths: list[float] = []
    gaps: list[float] = []
    # Round the ring, centre-to-centre spans sum to the lengths plus the gaps.
    while _ring_length_rad(sum(lengths) + sum(gaps), JAM_OFFSET_M) < 2 * np.pi:
        truck = truck_every > 0 and len(vehicles) % truck_every == truck_every - 1
        quads = _billboard_truck(rng) if truck else _jam_vehicle(rng)
        vehicles.append(quads)
        lengths.append(float(np.ptp(np.concatenate([q.corners[:, 0] for q in quads]))))
        gaps.append(rng.uniform(*JAM_GAP_M))
    # The last one would run into the first.
    vehicles.pop()
    lengths.pop()
    gaps.pop()
    lengths_arr, gaps_arr = np.array(lengths), np.array(gaps)
    spans = _ring_length_rad(0.5 * (lengths_arr + np.roll(lengths_arr, -1)) + gaps_arr, JAM_OFFSET_M)  # k to k + 1
    spans *= 2 * np.pi / spans.sum()  # share the room out: gaps only grow
    rate = rng.uniform(*speed_mps) / RING_MEAN_RADIUS
    omega = rng.uniform(0.25, 0.45)  # one stop-and-go cycle every 14-25 s
    surge_rad = surge * rate / omega  # speed swings between (1 -+ surge) x the mean
    theta0 = rng.uniform(0, 2 * np.pi)
    starts = theta0 + np.concatenate([[0.0], np.cumsum(spans[:-1])])
    lag = 2 * np.pi / len(vehicles)
    return [
        Mover(
            quads,
            float(th),
            rate,
            -JAM_OFFSET_M,
            surge_rad=surge_rad,
            surge_omega=omega,
            surge_phase=k * lag,
            group="jam",
        )
        for k, (quads, th) in enumerate(zip(vehicles, starts, strict=True))
    ]


def _crowd_band(rng: np.random.Generator) -> tuple[float, float]:
    """Where a group walks, as the (lo, hi) lateral offsets it may use: mostly the right half of the road and the
    right sidewalk (beside the camera's corridor), else the left sidewalk (behind the queue)."""
    if rng.random() < CROWD_RIGHT_SHARE:
        return CROWD_CORRIDOR_M, FACADE_OFFSET_M - 0.6
    return -(FACADE_OFFSET_M - 0.6), -(ROAD_HALF_WIDTH_M + 0.3)


def _walking_group(rng: np.random.Generator, theta: float) -> list[Mover]:
    """One group walking the camera's way around ring angle `theta`: a shared pace (with pauses: a surge), a
    shared slow sideways drift (the group drifts diagonally across its band and back), people scattered in a
    block a few metres long and `CROWD_WIDTH_M` wide. Shared, so the group moves coherently."""
    lo, hi = _crowd_band(rng)
    width = min(CROWD_WIDTH_M, hi - lo)
    drift = 0.5 * (hi - lo - width)  # the block's centre may swing this far from the band's middle
    drift_omega = rng.uniform(*CROWD_DRIFT_OMEGA)
    drift_phase = rng.uniform(0, 2 * np.pi)
    rate = rng.uniform(*CROWD_SPEED_MPS) / RING_MEAN_RADIUS
    pace_omega = rng.uniform(0.3, 0.6)
    surge_rad, surge_phase = CROWD_SURGE * rate / pace_omega, rng.uniform(0, 6.3)
    spread_rad = _ring_length_rad(rng.uniform(*CROWD_SPREAD_M))
    people = []
    for _ in range(int(rng.integers(*CROWD_SIZE))):
        offset = 0.5 * (lo + hi) + rng.uniform(-0.5, 0.5) * width
        along = theta + rng.uniform(-0.5, 0.5) * spread_rad
        mover = Mover(
            _pedestrian(rng, patterned=True),
            along,
            rate,
            offset,
            sway_m=drift,
            sway_omega=drift_omega,
            sway_phase=drift_phase,
            billboard=True,
            group="crowd",
            surge_rad=surge_rad,
            surge_omega=pace_omega,
            surge_phase=surge_phase,
        )
        people.append(mover)
    return people


def _walking_crowds(rng: np.random.Generator) -> list[Mover]:
    """Groups of pedestrians walking the camera's way at walking pace, spaced around the whole ring so that a
    camera walking the ring always has one near it. Nobody walks within `CROWD_CORRIDOR_M` of the centre line,
    where the trajectories run, so the camera never walks through a person.

    Why: people who keep about pace with the camera stay in view for seconds and move slowly and coherently in
    the image; their drift across the road and their pauses make their image motion inconsistent with the
    camera's (a group moving exactly parallel to the camera at a constant speed would look like static structure
    at another depth and pull nothing).
    """
    spacing = 2 * np.pi / CROWD_GROUPS
    thetas = np.arange(CROWD_GROUPS) * spacing + rng.uniform(0, spacing)
    return [person for theta in thetas for person in _walking_group(rng, float(theta))]


def _billboard_truck(rng: np.random.Generator) -> list[Quad]:
    """A truck box whose sides and ends are façades, labelled building: it looks and is labelled static, and
    drives."""
    length, height = rng.uniform(*HARD_TRUCK_LENGTH_M), rng.uniform(*HARD_TRUCK_HEIGHT_M)
    side, end = textures.facade(rng, 512, 224), textures.facade(rng, 160, 224)
    return box_quads(length, 2.5, height, side, end, textures.wall(rng, 96, 96), BUILDING)


def _advert_column(rng: np.random.Generator) -> list[Quad]:
    """An advertising column: a prism of `HARD_COLUMN_FACES` vertical quads round its own vertical axis, one
    poster-wall texture wrapped round it, labelled building."""
    radius, height = rng.uniform(*HARD_COLUMN_RADIUS_M), rng.uniform(*HARD_COLUMN_HEIGHT_M)
    strip_px = 40
    wrap = textures.wall(rng, strip_px * HARD_COLUMN_FACES, 256)
    angles = np.linspace(0.0, 2 * np.pi, HARD_COLUMN_FACES + 1)
    rim = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return [
        vertical_quad(rim[k], rim[k + 1], 0.0, height, wrap[:, k * strip_px : (k + 1) * strip_px].copy(), BUILDING)
        for k in range(HARD_COLUMN_FACES)
    ]


def _arc_rate(theta: float, offset_m: float) -> float:
    """Metres of arc per radian of ring angle on the line `offset_m` outward of the centre line at `theta`."""
    eps = 1e-4
    return float(np.linalg.norm(ring_point(theta + eps, offset_m)[0] - ring_point(theta - eps, offset_m)[0]) / eps / 2)


def _obstacles(quads: list[Quad]) -> np.ndarray:
    """`(K, 3)` (x, y, radius) of what a parked vehicle or a person must keep clear of: points along the foot of
    every pole and tree quad."""
    feet = [
        np.linspace(q.corners[3, :2], q.corners[2, :2], 5)
        for q in quads
        if q.label_id in (POLE, VEGETATION) and q.corners[:, 2].min() < 2.0
    ]
    return np.column_stack([np.concatenate(feet), np.full(5 * len(feet), 0.1)])


def _clear(obstacles: np.ndarray, position: np.ndarray, tangent: np.ndarray, half_extent: np.ndarray) -> bool:
    """Whether a footprint of `half_extent` (along, across) at `position` facing `tangent` keeps
    `HARD_CLEARANCE_M` from every obstacle."""
    rel = obstacles[:, :2] - position[:2]
    along = np.abs(rel @ tangent[:2])
    across = np.abs(rel @ np.array([tangent[1], -tangent[0]]))
    margin = obstacles[:, 2] + HARD_CLEARANCE_M
    return not np.any((along < half_extent[0] + margin) & (across < half_extent[1] + margin))


def _parking_row(rng: np.random.Generator, side: float, obstacles: np.ndarray) -> list[Mover]:
    """Vehicles parked bumper to bumper on one side's sidewalk edge all round the ring, skipping what is in the
    way (poles, trees, columns, bus stops). They never move; their class says moving."""
    offset = side * HARD_PARKED_OFFSET_M
    start = rng.uniform(0, 2 * np.pi)
    theta = start
    parked: list[Mover] = []
    while theta < start + 2 * np.pi:
        quads = _jam_vehicle(rng, HARD_PARKED_KINDS)
        half = 0.5 * np.ptp(np.concatenate([q.corners[:, :2] for q in quads]), axis=0)
        while theta < start + 2 * np.pi:
            centre = theta + half[0] / _arc_rate(theta, offset)
            end = centre + half[0] / _arc_rate(centre, offset)
            if end > start + 2 * np.pi - HARD_PARKED_GAP_M[0] / _arc_rate(start, offset):
                return parked  # the last one would touch the first
            position, tangent = ring_point(centre, offset)
            if _clear(obstacles, position, tangent, half):
                parked.append(Mover(quads, centre, 0.0, offset, reverse=bool(rng.random() < 0.5), group="parked"))
                theta = end + rng.uniform(*HARD_PARKED_GAP_M) / _arc_rate(end, offset)
                break
            theta += 0.25 / _arc_rate(theta, offset)
    return parked


def _standing_person(rng: np.random.Generator, theta: float, offset: float) -> Mover:
    """A person standing still: a billboard that turns to face the camera but never moves; class moving."""
    return Mover(_pedestrian(rng, patterned=rng.random() < 0.5), theta, 0.0, offset, billboard=True, group="standing")


def _hard_street(rng: np.random.Generator, static_quads: list[Quad]) -> list[Mover]:
    """The hard preset's own movers, where appearance is wrong both ways: advertising columns turning in place and
    oncoming billboard trucks (building class, moving), bus stops with people waiting, dense parking rows on both
    sides and people standing alone behind them (moving class, never moving)."""
    movers: list[Mover] = []
    street = _obstacles(static_quads)
    obstacles = [street]
    spacing = 2 * np.pi / HARD_COLUMNS
    for k, base in enumerate(np.arange(HARD_COLUMNS) * spacing + rng.uniform(0, spacing)):
        offset = (1.0 if k % 2 == 0 else -1.0) * HARD_COLUMN_OFFSET_M
        quads = _advert_column(rng)
        radius = float(np.hypot(*quads[0].corners[0, :2]))
        for _ in range(20):  # clear of the poles and trees (else the last try stands)
            theta = base + rng.uniform(-0.15, 0.15)
            position, tangent = ring_point(theta, offset)
            if _clear(street, position, tangent, np.array([radius, radius])):
                break
        spin = rng.choice([-1.0, 1.0]) * rng.uniform(*HARD_COLUMN_SPIN)
        movers.append(
            Mover(quads, theta, offset_m=offset, group="column", spin_rate=spin, spin_phase=rng.uniform(0, 6.3))
        )
        obstacles.append(np.array([[*position[:2], radius]]))
    for _ in range(HARD_BUS_STOPS):
        side, theta = rng.choice([-1.0, 1.0]), rng.uniform(0, 2 * np.pi)
        stop = ring_point(theta, side * HARD_PARKED_OFFSET_M)[0]
        obstacles.append(np.array([[*stop[:2], HARD_BUS_STOP_HALF_M]]))
        for _ in range(int(rng.integers(*HARD_BUS_STOP_PEOPLE))):  # waiting within the gap in the parking row
            offset = side * rng.uniform(ROAD_HALF_WIDTH_M + 0.8, FACADE_OFFSET_M - 0.6)
            along = rng.uniform(-1.0, 1.0) * (HARD_BUS_STOP_HALF_M - 0.3) / _arc_rate(theta, offset)
            movers.append(_standing_person(rng, theta + along, offset))
    blocked = np.concatenate(obstacles)
    for side in (-1.0, 1.0):
        movers += _parking_row(rng, side, blocked)
    placed = 0
    while placed < HARD_STANDING:  # behind the rows, clear of poles, trees and columns
        side, theta = rng.choice([-1.0, 1.0]), rng.uniform(0, 2 * np.pi)
        offset = side * rng.uniform(*HARD_STANDING_OFFSET_M)
        position, tangent = ring_point(theta, offset)
        if _clear(blocked, position, tangent, np.array([0.3, 0.3])):
            movers.append(_standing_person(rng, theta, offset))
            placed += 1
    mean_radius = np.hypot(RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y) / np.sqrt(2)
    for theta in np.linspace(0, 2 * np.pi, HARD_ONCOMING_TRUCKS, endpoint=False) + rng.uniform(0, 2 * np.pi):
        rate = -rng.uniform(*HARD_ONCOMING_SPEED_MPS) / mean_radius  # the outer lane runs clockwise
        movers.append(
            Mover(_billboard_truck(rng), float(theta), rate, LANE_OFFSET_M, reverse=True, group="billboard-truck")
        )
    return movers


def make_world(preset: str, seed: int) -> World:
    """The street for a preset: "static" (no movers, no vegetation, plain sky), "dynamic" (oncoming traffic,
    a stop-and-go queue and crowds walking the camera's way at walking pace), "loop" (lighter free-flowing traffic
    and walkers, no queue or crowds), "quiet" (one car each way, one parked, two walkers: alternated with "static"
    streets, movers are as rare as the smallest class of the paper's Table II), "canyon" (dynamic's movers between
    16-30 m façades, no trees: unstable is the cloudy sky alone, for the paper's Table II proportions: unstable
    2.7 %, moving 36 %, static 62 %), "hard" (appearance wrong both ways: dense parking rows on both sidewalk
    edges and people standing still, class moving but never moving; billboard trucks with façade sides, one in
    three of a really-stopping queue and two oncoming, and six advertising columns turning in place, class
    static but moving; plus lighter free traffic, walkers and dynamic's crowds; fewer trees).
    `bench/train_reweight_ablation.py --worlds ...` reports the class shares."""
    if preset not in PRESETS:
        raise MdvioError(f"world preset {preset!r} is not one of {', '.join(PRESETS)}")
    rng = np.random.default_rng([seed, 1])
    if preset == "canyon":
        buildings, tree_spots = _buildings(rng, CANYON_FACADE_HEIGHT_M, 0.0)
    else:
        buildings, tree_spots = _buildings(rng, wall_share=HARD_WALL_SHARE if preset == "hard" else LOW_WALL_SHARE)
    quads = _ground(rng) + buildings + _poles_and_signs(rng)
    if preset == "static":
        return World(quads, [], cloudy_sky=False, seed=seed)
    quads += _trees(rng, tree_spots)
    if preset in FREE_FLOW_DENSITY:
        return World(quads, _movers(rng, FREE_FLOW_DENSITY[preset]), cloudy_sky=True, seed=seed)
    if preset == "hard":
        movers = _movers(rng, HARD_TRAFFIC_DENSITY, jam=True)
        crowd_rng = np.random.default_rng([seed, 4])
        movers += _traffic_jam(crowd_rng, HARD_JAM_SPEED_MPS, HARD_JAM_SURGE, HARD_TRUCK_EVERY)
        movers += _walking_crowds(crowd_rng)
        movers += _hard_street(np.random.default_rng([seed, 5]), quads)
        return World(quads, movers, cloudy_sky=True, seed=seed)
    movers = _movers(rng, 1.0, jam=True)
    crowd_rng = np.random.default_rng([seed, 4])  # its own stream: the street above stays as it was
    movers += _traffic_jam(crowd_rng) + _walking_crowds(crowd_rng)
    return World(quads, movers, cloudy_sky=True, seed=seed)
