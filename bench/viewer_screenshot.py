"""Screenshot of the Rerun viewer showing a recording (`.rrd`), taken headless, so a README can show the viewer's own
output. The recording's blueprint (if it has one) decides the layout; the script knows nothing of its entities.

    python bench/viewer_screenshot.py RRD OUT.png [--size 1600x900] [--time SECONDS] [--timeline NAME]

Needs `rerun-sdk` (its bundled `rerun` binary, run with `--headless`) and an OpenGL driver: Mesa's llvmpipe
(`libEGL_mesa`, `swrast_dri.so`) is enough, with no display, X server or Vulkan. llvmpipe's desktop GL 4.5 lacks
`GL_EXT_color_buffer_float`, which the viewer needs (it fails with "Adapter does not support drawing to texture format
R32Float", and `--headless` hides that behind a panic "Failed to get render context"); so the viewer is started with
`MESA_GL_VERSION_OVERRIDE=3.0`, which makes wgpu fall back to an OpenGL ES 3.2 context that has it. A hardware GL
driver works too. The viewer runs with a throwaway HOME, so its settings (toasts and window buttons off) stay out of
the user's. The image is `--size` pixels (logical points at scale 1); the top bar keeps the viewer's own
"Software rasterizer" badge on llvmpipe.

`--time` moves the time cursor (paused) to SECONDS after the start of the timeline (`--timeline`, else the active
one); on a sequence timeline it is the sequence number. Without it the viewer's own choice stands (usually the end).
Exits 2 with a one-line error when the viewer cannot start or render.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rerun as rr

CONNECT_TIMEOUT_S = 20.0
ANSI = re.compile(r"\x1b\[[0-9;]*m")


class ViewerError(RuntimeError):
    """The headless viewer could not start, load the recording or render it."""


def parse_size(text: str) -> tuple[int, int]:
    """`WIDTHxHEIGHT` as `(width, height)`."""
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"size must look like 1600x900, not {text!r}") from exc
    if width < 64 or height < 64:
        raise argparse.ArgumentTypeError(f"size {text!r} is too small")
    return width, height


def rerun_binary() -> str:
    """The `rerun` binary that ships with the installed SDK, else the one on PATH."""
    with contextlib.suppress(ImportError):
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / "rerun"
        if bundled.is_file():
            return str(bundled)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError("no `rerun` binary found (pip install rerun-sdk)")
    return found


def free_port() -> int:
    """A TCP port on localhost that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def viewer_env(home: Path, renderer: str) -> dict[str, str]:
    """The environment for the headless viewer: a private HOME, no display, GLES on Mesa."""
    env = dict(os.environ)
    for key in ("DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(key, None)
    env.update(
        HOME=str(home),
        XDG_CONFIG_HOME=str(home / "config"),
        XDG_DATA_HOME=str(home / "data"),
        XDG_CACHE_HOME=str(home / "cache"),
    )
    if renderer == "gl":
        env.setdefault("MESA_GL_VERSION_OVERRIDE", "3.0")
    return env


def last_line(log: Path) -> str:
    """The most telling line of the viewer's log: its panic or error, else its last line."""
    text = ANSI.sub("", log.read_text(errors="replace"))
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    for marker in ("panicked", "ERROR", "Error"):
        for index, line in enumerate(lines):
            if marker in line:
                tail = lines[index + 1] if marker == "panicked" and index + 1 < len(lines) else ""
                return f"{line} {tail}".strip()
    return lines[-1] if lines else "(no output)"


def exited(proc: subprocess.Popen[bytes], log: Path) -> ViewerError:
    """The error for a viewer process that has exited, with the telling line of its log."""
    return ViewerError(f"the Rerun viewer exited ({proc.returncode}), it cannot render here: {last_line(log)}")


def connect(proc: subprocess.Popen[bytes], url: str, log: Path) -> rr.Viewer:
    """Connect to the viewer once it answers; raise if it dies or never answers."""
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise exited(proc, log)
        try:
            viewer = rr.Viewer.connect(url)
            viewer.get_state()
            return viewer
        except Exception:  # not listening yet
            time.sleep(0.2)
    raise ViewerError(f"viewer did not answer within {CONNECT_TIMEOUT_S:.0f} s: {last_line(log)}")


def seek(viewer: rr.Viewer, seconds: float, timeline_name: str | None) -> None:
    """Pause the time cursor `seconds` after the start of the timeline (sequence number on a sequence timeline)."""
    state = viewer.get_state()
    recording = next((rec for rec in state.recordings if rec.store_id == state.active_recording), None)
    if recording is None:
        raise ViewerError("no active recording to seek in")
    name = timeline_name or recording.current_timeline
    timeline = next((tl for tl in recording.timelines if tl.name == name), None)
    if timeline is None:
        names = ", ".join(tl.name for tl in recording.timelines) or "none"
        raise ViewerError(f"no timeline {name!r} in the recording (it has: {names})")
    nanos = int(timeline.start) + round(seconds * 1e9)  # the SDK reads a plain number as seconds, so pass numpy nanos
    if timeline.time_type == "sequence":
        viewer.set_time(name, sequence=int(seconds), play_state="paused")
    elif timeline.time_type == "duration":
        viewer.set_time(name, duration=np.timedelta64(nanos, "ns"), play_state="paused")
    else:
        viewer.set_time(name, timestamp=np.datetime64(nanos, "ns"), play_state="paused")


def settled_screenshot(viewer: rr.Viewer, settle_s: float, timeout_s: float) -> bytes:
    """A screenshot once two in a row, `settle_s` apart, are the same (data loaded, shaders built), or at timeout."""
    deadline = time.monotonic() + timeout_s
    previous = b""
    while True:
        time.sleep(settle_s)
        png = viewer.take_screenshot()
        if not png:
            raise ViewerError("viewer returned an empty screenshot")
        digest = hashlib.sha256(png).digest()
        if digest == previous or time.monotonic() > deadline:
            return png
        previous = digest


def screenshot(rrd: Path, out: Path, size: tuple[int, int], args: argparse.Namespace) -> None:
    """Start a headless viewer on a free port, load `rrd`, write its settled screenshot to `out`."""
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="rerun_shot_") as tmp:
        home = Path(tmp)
        log = home / "viewer.log"
        command = [rerun_binary(), "--headless", "--hide-welcome-screen", "--port", str(port)]
        command += ["--window-size", f"{size[0]}x{size[1]}"]
        if args.renderer != "auto":
            command += ["--renderer", args.renderer]
        with log.open("wb") as log_file:
            proc = subprocess.Popen(
                command, env=viewer_env(home, args.renderer), stdout=log_file, stderr=subprocess.STDOUT
            )
        try:
            viewer = connect(proc, f"rerun+http://127.0.0.1:{port}/relay", log)
            viewer.set_settings({"show_notification_toasts": False, "custom_window_decorations": False})
            viewer.open(str(rrd))
            deadline = time.monotonic() + args.timeout
            while viewer.get_state().loading and time.monotonic() < deadline:
                time.sleep(0.2)
            if args.time is not None:
                seek(viewer, args.time, args.timeline)
            png = settled_screenshot(viewer, args.settle, max(deadline - time.monotonic(), 0.0))
            if proc.poll() is not None:
                raise exited(proc, log)
            for view in viewer.get_state().views:
                for report in view.reports:
                    print(f"warning: view {view.name!r}: {report}", file=sys.stderr)
        except ViewerError:
            raise
        except Exception as exc:
            raise (exited(proc, log) if proc.poll() is not None else ViewerError(str(exc))) from exc
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(png)


def main() -> None:
    """Parse the arguments, take the screenshot, exit 2 with one line if the viewer cannot render."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rrd", type=Path, help="the Rerun recording (.rrd)")
    parser.add_argument("out", type=Path, help="where to write the PNG")
    parser.add_argument("--size", type=parse_size, default=(1600, 900), help="WIDTHxHEIGHT in pixels (1600x900)")
    parser.add_argument("--time", type=float, default=None, help="seconds after the timeline's start to show")
    parser.add_argument("--timeline", default=None, help="the timeline --time is on (default: the active one)")
    parser.add_argument("--renderer", choices=("gl", "vulkan", "auto"), default="gl", help="wgpu backend (gl)")
    parser.add_argument("--settle", type=float, default=1.0, help="seconds between screenshots compared (1.0)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for load and settle (60)")
    args = parser.parse_args()
    if not args.rrd.is_file():
        parser.error(f"no such recording: {args.rrd}")
    try:
        screenshot(args.rrd.resolve(), args.out, args.size, args)
    except ViewerError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(args.out)


if __name__ == "__main__":
    main()
