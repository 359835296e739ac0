"""Which inputs a batch runs: every sequence under a folder, or the paths a list file names.

A sequence is whatever `vio run --sequence` accepts (EuRoC folders, ROS bags with their Kalibr files beside them,
track replay CSVs); each kind is one recogniser in `_KINDS`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mdvio.datasets.rosbag.recording import is_bag
from mdvio.errors import InputError

LIST_SUFFIXES = (".txt", ".list")  # a ROOT file with one of these suffixes names the sequences, one a line


@dataclass(frozen=True)
class Sequence:
    """One input of a batch: its path, its kind and its name in the tables (unique within the batch)."""

    path: Path
    kind: str
    name: str


def _is_euroc_folder(path: Path) -> bool:
    return path.is_dir() and (path / "mav0").is_dir()


def _is_track_file(path: Path) -> bool:
    if not (path.is_file() and path.suffix == ".csv"):
        return False
    with path.open(newline="") as fh:
        return "row_type" in fh.readline().split(",")  # the replay format's first column; other CSVs are skipped


# a bag's calibration comes from the Kalibr files beside it (`datasets.open_sequence.kalibr_beside`)
_KINDS: tuple[tuple[str, Callable[[Path], bool]], ...] = (
    ("euroc", _is_euroc_folder),
    ("bag", is_bag),
    ("tracks", _is_track_file),
)


def sequence_kind(path: Path) -> str | None:
    """The kind of input `path` is (`euroc`, `bag`, `tracks`), or None when `vio run` cannot read it."""
    return next((kind for kind, recognises in _KINDS if recognises(path)), None)


def discover_sequences(root: str | Path) -> list[Sequence]:
    """The sequences of a batch: `root` itself when it is one, those a list file names, else every sequence under
    the folder `root` (in name order; a sequence folder is not searched further).

    Raises:
        InputError: `root` missing, a listed path that is no sequence, or no sequence at all.
    """
    root = Path(root)
    if not root.exists():
        raise InputError(f"{root}: no such file or folder")
    if sequence_kind(root) is not None:
        paths = [root]
        base = root.parent
    elif root.is_file() and root.suffix in LIST_SUFFIXES:
        paths, base = _read_list(root), root.parent
    elif root.is_dir():
        paths, base = _walk(root), root
    else:
        raise InputError(f"{root}: neither a sequence, a list file ({', '.join(LIST_SUFFIXES)}) nor a folder")
    if not paths:
        raise InputError(f"{root}: no sequences found (EuRoC folders holding mav0/, ROS bags, or track replay CSVs)")
    return _named(paths, base)


def _read_list(list_file: Path) -> list[Path]:
    paths = []
    for number, line in enumerate(list_file.read_text().splitlines(), start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        path = Path(text).expanduser()
        path = path if path.is_absolute() else list_file.parent / path
        if sequence_kind(path) is None:
            raise InputError(f"{list_file}:{number}: {text} is not a sequence `vio run` can read")
        paths.append(path)
    return paths


def _walk(root: Path) -> list[Path]:
    found = []
    for folder, dirs, files in os.walk(root):
        here = Path(folder)
        # hidden folders (a run's staging folder, version control) hold no inputs; a sequence is not searched on
        visible = sorted(d for d in dirs if not d.startswith("."))
        found += [here / d for d in visible if sequence_kind(here / d) is not None]
        dirs[:] = [d for d in visible if sequence_kind(here / d) is None]
        found += [here / f for f in sorted(files) if sequence_kind(here / f) is not None]
    return sorted(found)


def _named(paths: list[Path], base: Path) -> list[Sequence]:
    sequences, taken = [], set()
    for path in paths:
        try:
            name = path.relative_to(base).as_posix()
        except ValueError:
            name = path.name
        name = name.removesuffix(path.suffix) if path.is_file() else name
        unique, n = name, 2
        while unique in taken:
            unique, n = f"{name}-{n}", n + 1
        taken.add(unique)
        kind = sequence_kind(path)
        assert kind is not None
        sequences.append(Sequence(path.absolute(), kind, unique))  # workers (Ray: elsewhere) have their own cwd
    return sequences
