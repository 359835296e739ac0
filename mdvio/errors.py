"""The one project exception: user errors (bad file, bad flag, bad data) carry a message for the CLI."""


class MdvioError(Exception):
    """A user-facing error. The CLI prints its message on one line of stderr and exits with code 2.

    The message names the file (or flag) and what is wrong with it.
    """


class InputError(MdvioError):
    """A file could not be read or holds invalid data."""


class InvalidValueError(MdvioError, ValueError):
    """A setting (a flag or a config field) outside what it may be: a ValueError to Python callers too."""
