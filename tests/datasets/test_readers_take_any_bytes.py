"""Any bytes in a CSV, a sensor YAML or a trajectory file give a parsed result or a one-line InputError, never
another exception (property-based: hypothesis writes the files)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mdvio.calib.euroc_yaml import read_euroc_camera_yaml, read_euroc_imu_yaml
from mdvio.datasets.euroc.csv_files import parse_numbers, read_rows
from mdvio.errors import InputError
from mdvio.eval.trajectory_io import read_trajectory
from tests.helpers import shared_path

SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

# bytes around the shape of the real files: their own lines, cut, repeated and spliced with arbitrary bytes
_NUMBERISH = st.sampled_from([b"0", b"-1", b"1e9", b"nan", b"inf", b"1403715273262142976", b"9.81", b"", b" ", b"x"])
_LINE = st.lists(_NUMBERISH | st.binary(max_size=6), max_size=9).map(lambda parts: b",".join(parts))
_CSV = st.lists(_LINE, max_size=12).map(lambda lines: b"\n".join(lines)) | st.binary(max_size=300)


def _write(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


@SETTINGS
@given(data=_CSV)
def test_euroc_csv_reader_parses_or_raises_input_error(tmp_path_factory, data):
    path = _write(tmp_path_factory.mktemp("csv"), "data.csv", data)
    warnings: Counter = Counter()
    try:
        t_ns, fields = read_rows(path, 6, "imu0", warnings)
        t_ns, values = parse_numbers(t_ns, fields, 6, "imu0", warnings)
    except InputError as err:
        assert str(path) in str(err) and "\n" not in str(err)
        return
    assert len(t_ns) == len(values) and values.shape[1:] == (6,)


def _mutations(original: bytes):
    """The real file cut, with bytes replaced or inserted: most mutants stay close to a valid file."""
    n = len(original)
    cut = st.integers(0, n).map(lambda i: original[:i])
    splice = st.tuples(st.integers(0, n), st.integers(0, 8), st.binary(max_size=8)).map(
        lambda t: original[: t[0]] + t[2] + original[t[0] + t[1] :]
    )
    return cut | splice | st.binary(max_size=200)


def _yaml_case(reader, name: str):
    original = (shared_path("euroc_v101_micro") / "mav0" / name / "sensor.yaml").read_bytes()

    @SETTINGS
    @given(data=_mutations(original))
    def check(tmp_path_factory, data):
        path = _write(tmp_path_factory.mktemp("yaml"), "sensor.yaml", data)
        try:
            reader(path, name=name)
        except InputError as err:
            assert str(path) in str(err) and "\n" not in str(err)

    return check


def test_camera_sensor_yaml_reader_parses_or_raises_input_error(tmp_path_factory):
    _yaml_case(read_euroc_camera_yaml, "cam0")(tmp_path_factory)


def test_imu_sensor_yaml_reader_parses_or_raises_input_error(tmp_path_factory):
    _yaml_case(read_euroc_imu_yaml, "imu0")(tmp_path_factory)


_TUM_LINE = st.lists(_NUMBERISH | st.binary(max_size=5), min_size=0, max_size=9).map(lambda p: b" ".join(p))


@SETTINGS
@given(data=st.lists(_TUM_LINE, max_size=10).map(lambda lines: b"\n".join(lines)) | st.binary(max_size=300))
def test_trajectory_reader_parses_or_raises_input_error(tmp_path_factory, data):
    path = _write(tmp_path_factory.mktemp("traj"), "trajectory.txt", data)
    try:
        trajectory = read_trajectory(path, "auto")
    except InputError as err:
        assert str(path) in str(err) and "\n" not in str(err)
        return
    assert len(trajectory.t_s) == len(trajectory.p)
