"""The one project exception: user errors (bad file, bad flag, bad data) carry a message for the CLI."""


class MdvioError(Exception):
    """A user-facing error. The CLI prints its message on one line of stderr and exits with code 2.

    The message names the file (or flag) and what is wrong with it.
    """

    exit_code = 2


class InputError(MdvioError):
    """A file could not be read or holds invalid data."""


class OutputError(MdvioError):
    """A result could not be written (full disk, read-only file system, no permission)."""


def not_text_error(path: object, err: UnicodeDecodeError) -> InputError:
    """The one-line error for a file that is not UTF-8 text, naming the first bad byte and where it is."""
    return InputError(f"{path}: not UTF-8 text (byte 0x{err.object[err.start]:02x} at offset {err.start})")


class InvalidValueError(MdvioError, ValueError):
    """A setting (a flag or a config field) outside what it may be: a ValueError to Python callers too."""


class EstimateFailedError(MdvioError):
    """A run that ended without a usable estimate: `status` is "failed" (no pose) or "diverged" (a divergence it
    never recovered from). The CLI exits 3, so a script tells it from a refused input (2)."""

    exit_code = 3

    def __init__(self, status: str, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason
