"""The moving start alone: its scale, gyro bias and gravity against the simulated truth, and its checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.backend.estimator import NOMINAL_FOCAL_PX, UNCERTAIN_START_SCALE, VioEstimator
from mdvio.backend.gyro_rotation_factor import GyroRotation, gyro_rotation_error
from mdvio.backend.init_alignment import held_samples, preintegrate, solve_scale_gravity_velocity
from mdvio.backend.init_structure import up_to_scale_structure
from mdvio.backend.initialization import Initializer, InitResult
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import Trajectory, make_trajectory
from mdvio.datasets.synthetic.tracks import simulate_tracks
from mdvio.datasets.synthetic.world import make_world
from mdvio.vio.studies.backend_scenario import DEFAULT_TRACKS, SYNTHETIC_CONFIG

GYRO_SIGMA = EUROC_IMU_NOISE.gyro_noise_density * np.sqrt(EUROC_IMU_NOISE.rate_hz)
ACCEL_SIGMA = EUROC_IMU_NOISE.accel_noise_density * np.sqrt(EUROC_IMU_NOISE.rate_hz)


def _walk(seed: int, duration: float = 3.0, bias_gyro0: np.ndarray | None = None):
    """A hand-held walk that is moving from its first frame: truth, simulated IMU and 50 tracks of 1 px noise."""
    traj = make_trajectory("handheld", duration, seed=seed, static_start_s=0.0)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=seed, bias_gyro0=bias_gyro0)
    points = make_world("static", seed=seed).sample_static_points(20000, seed=seed)
    frames = simulate_tracks(traj.T_W_B, duration, EUROC_T_B_C0, points, seed=seed, config=DEFAULT_TRACKS)
    return traj, sim, frames


def _start(sim, frames) -> tuple[InitResult | None, Initializer]:
    init = Initializer(
        EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE.gravity, SYNTHETIC_CONFIG, (GYRO_SIGMA, ACCEL_SIGMA)
    )
    for frame in frames:
        result = init.add_frame(frame, sim.imu)
        if result is not None:
            return result, init
    return None, init


def _up_angle_deg(T_W_B: np.ndarray, T_true: np.ndarray) -> float:
    """Angle between the estimated and the true gravity direction in the body frame, deg."""
    a, b = T_W_B[:3, :3].T @ [0.0, 0.0, 1.0], T_true[:3, :3].T @ [0.0, 0.0, 1.0]
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _scale_ratio(result: InitResult, traj: Trajectory) -> float:
    t = [f.t_ns * 1e-9 for f in result.frames]
    est = result.T_W_B[-1][:3, 3] - result.T_W_B[0][:3, 3]
    return float(np.linalg.norm(est) / np.linalg.norm(traj.T_W_B(t[-1])[:3, 3] - traj.T_W_B(t[0])[:3, 3]))


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_a_moving_start_finds_scale_gyro_bias_and_gravity(seed):
    # Everything from the first 1.5 s (the alignment window), in one attempt: metric scale and speed within 6 %,
    # gyro bias within twice its prior, gravity within 1.5 deg, loose enough for the spread over these seeds.
    traj, sim, frames = _walk(seed)
    result, init = _start(sim, frames)
    assert result is not None and result.mode == "moving" and init.attempts == 1
    t_last = result.frames[-1].t_ns * 1e-9
    assert t_last == pytest.approx(SYNTHETIC_CONFIG.moving_start.init_window_s, abs=0.06)
    assert _scale_ratio(result, traj) == pytest.approx(1.0, abs=0.06)
    i = int(np.searchsorted(sim.imu.t_ns, result.frames[-1].t_ns))
    assert np.abs(result.bias_gyro - sim.bias_gyro[i]).max() < 0.010  # rad/s; the prior is 0.005 per axis
    assert _up_angle_deg(result.T_W_B[-1], traj.T_W_B(t_last)) < 1.5
    speeds = np.linalg.norm(result.v_W, axis=1)
    true_speeds = [
        np.linalg.norm(traj.T_W_B(t + 1e-4)[:3, 3] - traj.T_W_B(t - 1e-4)[:3, 3]) / 2e-4
        for t in (f.t_ns * 1e-9 for f in result.frames)
    ]
    assert np.mean(speeds) == pytest.approx(np.mean(true_speeds), rel=0.06)


@pytest.mark.parametrize("seed", [3, 4])
def test_a_moving_start_finds_a_real_sized_gyro_bias(seed):
    # EuRoC V1_01's gyro bias (0.077 rad/s about z; the simulator's own spread is 5 mrad/s). A start that holds the
    # camera to the gyro at an assumed zero bias reads ~0 here and diverges on the real eqvio file cut in flight.
    true_bias = np.array([-0.0025, 0.021, 0.077])
    traj, sim, frames = _walk(seed, bias_gyro0=true_bias)
    result, init = _start(sim, frames)
    assert result is not None and init.attempts == 1
    i = int(np.searchsorted(sim.imu.t_ns, result.frames[-1].t_ns))
    assert np.abs(result.bias_gyro - sim.bias_gyro[i]).max() < 0.006
    assert _scale_ratio(result, traj) == pytest.approx(1.0, abs=0.06)


def _start_with(sim, frames, max_scale_rel_sigma: float) -> tuple[InitResult, Initializer]:
    moving_start = dataclasses.replace(SYNTHETIC_CONFIG.moving_start, init_max_scale_rel_sigma=max_scale_rel_sigma)
    cfg = dataclasses.replace(SYNTHETIC_CONFIG, moving_start=moving_start)
    init = Initializer(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE.gravity, cfg, (GYRO_SIGMA, ACCEL_SIGMA))
    result = next((r for r in (init.add_frame(f, sim.imu) for f in frames) if r is not None), None)
    assert result is not None, "no start within the walk"
    return result, init


SCALE_TEST = 0.08  # `init_max_scale_rel_sigma` as measured in docs/results.md ("Moving starts"); off by default


@pytest.mark.parametrize("seed", [5, 15, 23, 27])
def test_a_window_that_leaves_the_scale_uncertain_waits(seed):
    # Of the 30 walks in docs/results.md ("Moving starts"), those whose first accepted window, without the scale
    # test (the default), started at 0.29-0.53 of the scale and up to 5.9 deg tilted; with it they wait 0.1-0.8 s
    # for a window that pins the scale.
    traj, sim, frames = _walk(seed)
    ungated, _ = _start_with(sim, frames, SYNTHETIC_CONFIG.moving_start.init_max_scale_rel_sigma)
    assert _scale_ratio(ungated, traj) < 0.6
    result, _ = _start_with(sim, frames, SCALE_TEST)
    assert result.frames[-1].t_ns > ungated.frames[-1].t_ns
    assert 0.75 < _scale_ratio(result, traj) < 1.33
    t_last = result.frames[-1].t_ns * 1e-9
    assert _up_angle_deg(result.T_W_B[-1], traj.T_W_B(t_last)) < 2.5


@pytest.mark.parametrize(("seed", "uncertain"), [(3, False), (15, True)])
def test_a_start_on_an_uncertain_scale_is_said(seed, uncertain, caplog):
    # Seed 15's first window gives 0.29 of the scale (above): the run says so at its start, and the report keeps
    # the sigma; seed 3's is right and says nothing.
    _, sim, frames = _walk(seed)
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, config=SYNTHETIC_CONFIG)
    est.add_imu(sim.imu)
    with caplog.at_level("WARNING", logger="mdvio.backend.estimator"):
        for frame in frames:
            est.add_frame(frame)
    report = est.report()
    assert report.init_mode == "moving" and report.init_scale_rel_sigma is not None
    assert (report.init_scale_rel_sigma > UNCERTAIN_START_SCALE) == uncertain
    said = [r.getMessage() for r in caplog.records if "uncertain scale" in r.getMessage()]
    assert len(said) == int(uncertain)


def _alignment_inputs(traj: Trajectory, sim, t_s: np.ndarray, scale: float):
    """The linear alignment's inputs at frame times `t_s`, from the truth: camera centres in the first camera's
    frame divided by `scale`, rotations `R_C0_Bi`, and the IMU preintegrated at the true gyro bias."""
    T_W_C = [traj.T_W_B(t) @ EUROC_T_B_C0 for t in t_s]
    T_C0_W = np.linalg.inv(T_W_C[0])
    c = [(T_C0_W @ T)[:3, 3] / scale for T in T_W_C]
    R = [T_C0_W[:3, :3] @ traj.T_W_B(t)[:3, :3] for t in t_s]
    t_ns = (t_s * 1e9).astype(np.int64) + sim.imu.t_ns[0]
    i = int(np.searchsorted(sim.imu.t_ns, t_ns[0]))
    deltas = [preintegrate(held_samples(sim.imu, t_ns[k], t_ns[k + 1]), sim.bias_gyro[i]) for k in range(len(t_s) - 1)]
    return c, R, deltas


def test_the_alignment_says_how_well_its_window_pins_the_scale():
    # Exact centres give the scale and a small uncertainty; centres off by 3 % of the window's path (what a poor
    # up-to-scale structure gives) make it uncertain beyond what a start accepts, so such a window waits.
    traj, sim, _ = _walk(3)  # seed 2's accelerometer bias (0.16 m/s^2, which the alignment ignores) costs 27 %
    t_s = np.arange(0.0, 1.5001, 0.1)
    c, R, deltas = _alignment_inputs(traj, sim, t_s, scale=3.0)
    exact = solve_scale_gravity_velocity(c, R, deltas, EUROC_T_B_C0[:3, 3], EUROC_IMU_NOISE.gravity)
    assert exact.scale == pytest.approx(3.0, rel=0.03)
    assert exact.scale_rel_sigma < 0.02
    path = sum(np.linalg.norm(b - a) for a, b in zip(c[:-1], c[1:], strict=True))
    rng = np.random.default_rng(0)
    noisy = [c[0]] + [ci + rng.normal(0.0, 0.03 * path, 3) for ci in c[1:]]
    poor = solve_scale_gravity_velocity(noisy, R, deltas, EUROC_T_B_C0[:3, 3], EUROC_IMU_NOISE.gravity)
    assert poor.scale_rel_sigma > SCALE_TEST


def test_the_structure_spans_frames_the_window_ends_do_not_share():
    # Seed 1's camera pans: its first and last alignment frames share 2 of 50 tracks, so a structure built on
    # that one pair could not start in this window; the incremental one places every frame.
    _, _, frames = _walk(1)
    window = frames[: int(SYNTHETIC_CONFIG.moving_start.init_window_s * 20) + 1 : 2]
    shared = np.intersect1d(window[0].track_ids, window[-1].track_ids)
    assert len(shared) < 5
    structure = up_to_scale_structure(window, SYNTHETIC_CONFIG.moving_start, NOMINAL_FOCAL_PX)
    assert structure is not None
    poses, j = structure
    assert len(poses) == len(window) and 0 < j < len(window) - 1
    assert np.linalg.norm(poses[j][:3, 3]) == pytest.approx(1.0, abs=1e-6)  # the pair that fixes the scale


def _rot(v) -> np.ndarray:
    return Rotation.from_rotvec(v).as_matrix()


def test_the_gyro_rotation_factor_jacobians_match_numerical_differences():
    rng = np.random.default_rng(0)
    meas = GyroRotation(_rot(rng.normal(0, 0.05, 3)), -0.1 * np.eye(3) + rng.normal(0, 0.002, (3, 3)), 1e-4)
    b0, b = np.zeros(3), np.array([0.02, -0.05, 0.08])
    R_i = _rot(rng.normal(0, 1.0, 3))
    R_j = R_i @ meas.at(b, b0) @ _rot(rng.normal(0, 0.003, 3))  # a few mrad off the gyro: a real residual
    e, H_i, H_j, H_b = gyro_rotation_error(meas, b0, R_i, R_j, b)
    assert 1e-3 < np.linalg.norm(e) < 1e-2
    eps = 1e-6
    for k in range(3):
        d = eps * np.eye(3)[k]
        num_i = (gyro_rotation_error(meas, b0, R_i @ _rot(d), R_j, b)[0] - e) / eps
        num_j = (gyro_rotation_error(meas, b0, R_i, R_j @ _rot(d), b)[0] - e) / eps
        num_b = (gyro_rotation_error(meas, b0, R_i, R_j, b + d)[0] - e) / eps
        # small-angle Jacobians: right within the residual's size (~5e-3), not to the last digit
        np.testing.assert_allclose(H_i[:, k], num_i, atol=1e-2)
        np.testing.assert_allclose(H_j[:, k], num_j, atol=1e-2)
        np.testing.assert_allclose(H_b[:, k], num_b, atol=2e-3)
