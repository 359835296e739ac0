"""Errors raised by the evaluation package: user-facing (bad file, no overlap, degenerate alignment)."""

from mdvio.errors import InputError, MdvioError


class TrajectoryFileError(InputError):
    """A trajectory file is missing, malformed or holds invalid values."""


class EvaluationError(MdvioError):
    """The trajectories cannot be compared: no time overlap, too few pairs, degenerate alignment."""
