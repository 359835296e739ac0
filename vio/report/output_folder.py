"""A run's output folder: an earlier result is never lost to a rerun, a failed run or a killed one.

A new or empty `--out` is written directly, pose by pose (a user can follow `trajectory.txt` live). A folder
holding an earlier result is refused unless `--overwrite`; then the run writes into a staging folder beside it,
and only when it ends (finished, or stopped by Ctrl-C / SIGTERM with its poses) are the earlier files removed and
the new ones moved in, each by a rename. A run that fails leaves the earlier result as it was; a killed run
(SIGKILL) leaves it too, with the staging folder beside it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from mdvio.errors import InputError

STAGING_PREFIX = "."
STAGING_SUFFIX = ".partial"


def staging_path(out: Path) -> Path:
    """The staging folder of `out`, beside it (same file system, so the final moves are renames)."""
    return out.parent / f"{STAGING_PREFIX}{out.name}{STAGING_SUFFIX}-{os.getpid()}"


def check_output_folder(out: Path, overwrite: bool) -> None:
    """Raise InputError unless `out` can take a new result: absent, an empty folder, or any folder with
    `overwrite`; never a file or a path under a file."""
    for parent in (out, *out.parents):
        if parent.exists() and not parent.is_dir():
            raise InputError(f"{out}: {parent} is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise InputError(f"{out}: not empty (an earlier run?); pass --overwrite to replace what is there")


def _publish(staging: Path, out: Path) -> None:
    """Replace `out`'s content by `staging`'s: the earlier files go first, so no stale plot stays beside new
    results."""
    out.mkdir(parents=True, exist_ok=True)
    for old in out.iterdir():
        shutil.rmtree(old) if old.is_dir() and not old.is_symlink() else old.unlink()
    for new in staging.iterdir():
        os.replace(new, out / new.name)
    staging.rmdir()


@contextlib.contextmanager
def staged_output(out: Path, overwrite: bool) -> Iterator[Path]:
    """Check `out` (see `check_output_folder`) and yield the folder to write the run into: `out` itself when it
    holds nothing, else a staging folder whose files replace `out`'s when the block ends normally or by
    KeyboardInterrupt; on any other exception the staging folder is removed and `out` keeps what it held.

    Raises:
        InputError: for an unusable `out`, or when the folder cannot be made (read-only parent, ...).
    """
    check_output_folder(out, overwrite)
    if not (out.is_dir() and any(out.iterdir())):
        _make_folder(out, out)
        yield out
        return
    staging = staging_path(out)
    shutil.rmtree(staging, ignore_errors=True)
    _make_folder(staging, out)
    try:
        yield staging
    except KeyboardInterrupt:
        _publish(staging, out)
        raise
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _publish(staging, out)


def _make_folder(folder: Path, out: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"{out}: cannot be written ({err.strerror})") from err
