"""The eqvio replay reader on GTSAM's real bundled file, and its error messages on broken files."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.datasets.track_file import bundled_eqvio_path, read_track_file
from mdvio.errors import InputError


@pytest.fixture(scope="module")
def eqvio():
    path = bundled_eqvio_path()
    if not path.exists():
        pytest.skip(f"gtsam wheel has no {path}")
    return read_track_file(path)


def test_eqvio_streams_have_the_documented_rates(eqvio):
    imu_dt = np.diff(eqvio.imu.t_ns) * 1e-9
    frame_dt = np.diff([f.t_ns for f in eqvio.frames]) * 1e-9
    assert len(eqvio.imu) == 6001 and len(eqvio.frames) == 601
    assert np.median(imu_dt) == pytest.approx(0.005, abs=1e-6)  # 200 Hz
    assert np.median(frame_dt) == pytest.approx(0.05, abs=1e-6)  # 20 Hz
    assert np.all(frame_dt > 0) and np.all(imu_dt > 0)


def test_eqvio_still_imu_measures_gravity(eqvio):
    still = eqvio.imu.between(eqvio.imu.t_ns[0], eqvio.imu.t_ns[0] + int(2e9))
    assert np.linalg.norm(still.accel.mean(axis=0)) == pytest.approx(9.8, abs=0.1)
    assert np.linalg.norm(still.gyro.mean(axis=0)) < 0.1


def test_eqvio_extrinsic_is_euroc_cam0(eqvio):
    np.testing.assert_allclose(eqvio.T_B_C, EUROC_T_B_C0, atol=1e-9)
    assert eqvio.intrinsics[0] == pytest.approx(458.654)


def test_eqvio_features_are_normalised_and_tracked(eqvio):
    xy = np.concatenate([f.xy for f in eqvio.frames])
    assert np.all(np.abs(xy) < 1.5)  # 752 px / 458 px focal: |x| < 0.85 in the image
    shared = [
        len(np.intersect1d(a.track_ids, b.track_ids)) for a, b in zip(eqvio.frames[:-1], eqvio.frames[1:], strict=True)
    ]
    assert np.median(shared) >= 10


def _write(tmp_path, rows: list[str]):
    header = (
        "row_type,t_abs,t_rel,seq,frame_idx,landmark_id,gx,gy,gz,ax,ay,az,"
        "bgx,bgy,bgz,bax,bay,baz,u_norm,v_norm,key,value"
    )
    path = tmp_path / "t.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(InputError, match="nope.csv"):
        read_track_file(tmp_path / "nope.csv")


def test_file_without_extrinsic_is_rejected(tmp_path):
    imu = "imu,1.0,0,1,,,0,0,0,0,0,9.8,0,0,0,0,0,0,,,,"
    imu2 = "imu,1.005,0,2,,,0,0,0,0,0,9.8,0,0,0,0,0,0,,,,"
    feat = "vision_feature,1.0,0,0,0,1,,,,,,,,,,,,,0.1,0.2,,"
    with pytest.raises(InputError, match="extrinsic"):
        read_track_file(_write(tmp_path, [imu, imu2, feat]))


def test_bad_number_names_the_line(tmp_path):
    imu = "imu,1.0,0,1,,,0,zero,0,0,0,9.8,0,0,0,0,0,0,,,,"
    with pytest.raises(InputError, match="line 2"):
        read_track_file(_write(tmp_path, [imu]))
