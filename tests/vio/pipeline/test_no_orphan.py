"""A `vio run` killed outright (SIGKILL, the OOM killer) leaves no backend child behind."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads children from Linux /proc")


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.exists() else []


def _alive(pid: int) -> bool:
    """Running or sleeping; a zombie (exited, not yet reaped by whoever adopted it) counts as gone."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def _wait(condition, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return False


def test_sigkilled_run_takes_its_backend_child_with_it(synthetic_dynamic_3s, tmp_path):
    argv = [sys.executable, "-m", "mdvio.vio.cli", "run", "--sequence", str(synthetic_dynamic_3s)]
    run = subprocess.Popen([*argv, "--out", str(tmp_path / "run"), "--quiet"], stdout=subprocess.PIPE)
    try:
        assert _wait(lambda: _children(run.pid), 60.0), "the run never started its backend child"
        children = _children(run.pid)
        time.sleep(0.5)  # let it get into its frame loop
        os.kill(run.pid, signal.SIGKILL)
        run.wait(timeout=10)
        assert _wait(lambda: not any(_alive(c) for c in children), 10.0), "the backend child outlived its parent"
        assert run.stdout.read() is not None  # stdout reaches EOF: no child holds it open
    finally:
        if run.poll() is None:
            run.kill()
