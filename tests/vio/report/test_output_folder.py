"""`vio run --out DIR`: an earlier result is refused, or replaced whole with `--overwrite`, never half-lost."""

from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main

ORACLE = ["--classifier", "oracle", "--descriptor", "orb", "--quiet"]


def _earlier_result(out):
    out.mkdir()
    (out / "trajectory.txt").write_text("# timestamp tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n")
    (out / "trajectory.png").write_bytes(b"an old plot")
    return {p.name: p.read_bytes() for p in out.iterdir()}


def test_a_folder_with_an_earlier_result_is_refused_and_kept(synthetic_dynamic_3s, tmp_path, capsys):
    out = tmp_path / "run"
    before = _earlier_result(out)
    assert main(["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(out), *ORACLE]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--overwrite" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_failing_overwrite_keeps_the_earlier_result(tmp_path, capsys):
    out, not_a_sequence = tmp_path / "run", tmp_path / "empty"
    not_a_sequence.mkdir()
    before = _earlier_result(out)
    assert main(["run", "--sequence", str(not_a_sequence), "--out", str(out), "--overwrite", *ORACLE]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "run"]  # no staging folder left behind


def test_overwrite_replaces_the_whole_earlier_result(synthetic_dynamic_3s, tmp_path):
    out = tmp_path / "run"
    _earlier_result(out)
    assert main(["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(out), "--overwrite", *ORACLE]) == 0
    assert not (out / "trajectory.png").exists()  # the old plot does not stay beside the new results
    assert len(read_trajectory(out / "trajectory.txt")) > 20 and (out / "report.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_out_that_is_a_file_or_under_one_is_one_line_and_exit_2(tmp_path, capsys):
    a_file = tmp_path / "file.txt"
    a_file.write_text("not a folder")
    for out in (a_file, a_file / "run"):
        assert main(["run", "--sequence", str(tmp_path), "--out", str(out), *ORACLE]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "is a file" in err
    assert a_file.read_text() == "not a folder"
