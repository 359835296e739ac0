"""Reading a user's text file: its UTF-8 text, or one line saying why not (the file and the problem)."""

from __future__ import annotations

from pathlib import Path

from mdvio.errors import InputError, not_text_error


def read_text(path: Path, what: str = "", error: type[InputError] = InputError) -> str:
    """The UTF-8 text of `path`; `error` (an InputError) naming the file when it cannot be read or is not UTF-8.
    `what` says what the file is in the message (`cannot read calibration file (...)`)."""
    try:
        return path.read_text(encoding="utf-8")
    except OSError as err:
        raise error(f"{path}: cannot read {what + ' ' if what else ''}({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise error(str(not_text_error(path, err))) from None
