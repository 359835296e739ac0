"""The view's thread: records reach the writers in order, a file gets every frame, a live view alone drops frames
when its writer falls behind; track tails; the ground truth aligned onto the estimate; a missing extra is one
line naming it."""

import sys
import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.errors import InputError
from mdvio.eval.trajectory import Trajectory
from mdvio.vio.cli import main
from mdvio.vio.viewer.events import EventView, FrameView
from mdvio.vio.viewer.groundtruth import aligned_groundtruth
from mdvio.vio.viewer.run_view import RunView, TrackTails, open_view


class _SlowWriter:
    """Takes records only while `gate` is open (a viewer that cannot keep up)."""

    def __init__(self) -> None:
        self.items: list = []
        self.gate = threading.Event()
        self.closed = False

    def write(self, item) -> None:
        self.gate.wait()
        self.items.append(item)

    def close(self) -> None:
        self.closed = True


def _frame(i: int) -> FrameView:
    uv = np.array([[10.0 + i, 20.0]], np.float32)
    image = np.full((24, 32), i % 256, np.uint8)
    z = np.zeros(0, np.int64)
    return FrameView(i, i * 50_000_000, image, np.zeros((0, 2)), z, z.astype(bool), np.array([7]), uv, 1, {}, {})


@pytest.mark.parametrize("live", [False, True])
def test_a_file_gets_every_frame_and_a_live_view_drops_when_behind(live):
    writer = _SlowWriter()
    view = RunView([writer], drop_when_behind=live)
    n = 100  # more than the queue holds
    opener = threading.Timer(0.5, writer.gate.set)  # the writer catches up only later
    opener.start()
    for i in range(n):
        view.put(_frame(i))
    view.put(EventView(0, "reset", "never dropped"))
    view.close()
    opener.join()
    frames = [item for item in writer.items if isinstance(item, FrameView)]
    assert writer.closed and isinstance(writer.items[-1], EventView)
    assert [f.index for f in frames] == sorted(f.index for f in frames)  # in order
    if live:
        assert view.dropped_frames > 0 and len(frames) == n - view.dropped_frames
    else:
        assert view.dropped_frames == 0 and len(frames) == n
    assert all(f.jpeg is not None and f.jpeg[:2] == b"\xff\xd8" for f in frames)


def test_a_failing_writer_stops_the_view_not_the_run():
    class Broken:
        def write(self, item) -> None:
            raise OSError("disk full")

        def close(self) -> None:
            pass

    view = RunView([Broken()])
    for i in range(3):
        view.put(_frame(i))
    view.close()
    assert view.error == "OSError: disk full"


def test_tails_hold_each_live_tracks_last_positions():
    tails = TrackTails(length=3)
    for k in range(5):
        lines = tails.update(np.array([1, 2]), np.array([[k, 0.0], [k, 1.0]]))
    np.testing.assert_array_equal(lines[0], [[2, 0], [3, 0], [4, 0]])
    lines = tails.update(np.array([2, 9]), np.array([[5, 1.0], [0, 0.0]]))  # track 1 gone, 9 new
    assert [len(line) for line in lines] == [3, 1]


def test_the_ground_truth_is_moved_onto_the_estimate():
    rng = np.random.default_rng(3)
    t = np.arange(200) * 0.05
    p = np.cumsum(rng.normal(size=(200, 3)) * 0.05, axis=0)
    R = Rotation.from_euler("xyz", [0.1, -0.2, 1.0]).as_matrix()
    est = Trajectory(t, p)
    truth = Trajectory(t, p @ R.T + np.array([3.0, -1.0, 0.5]))  # the same path in another world frame
    shown = aligned_groundtruth(truth, est)
    assert shown is not None
    np.testing.assert_allclose(shown.p_W, p, atol=1e-9)
    assert aligned_groundtruth(truth, Trajectory(t[:2] + 100.0, p[:2])) is None  # nothing overlaps


def test_without_the_extra_the_viewer_is_one_line_naming_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    with pytest.raises(InputError, match=r"mdvio\[viz\]"):
        open_view(rrd=tmp_path / "x.rrd")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "trajectory.txt").write_text("0 0 0 0 0 0 0 1\n")
    assert main(["view", str(tmp_path / "run"), "--rrd", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mdvio[viz]" in err[0]
    assert not (tmp_path / "x.rrd").exists()


@pytest.mark.parametrize(
    ("address", "says"), [("rerun+http://127.0.0.1:1/proxy", "no viewer answers"), ("localhost:9876", "expected")]
)
def test_a_viewer_address_that_answers_nothing_is_refused_before_the_run(address, says):
    pytest.importorskip("rerun")
    with pytest.raises(InputError, match=says):
        open_view(viewer=address)
