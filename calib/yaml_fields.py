"""Loading calibration YAML and pulling typed fields out of it, with errors that name the file and the field."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mdvio.errors import InputError
from mdvio.text_files import read_text

# OpenCV's FileStorage writes "%YAML:1.0", which is not a valid YAML 1.1 directive for PyYAML.
_OPENCV_DIRECTIVE = re.compile(r"^%YAML[: ]?1\.\d\s*$", re.MULTILINE)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """The top-level mapping of a YAML file (an EuRoC `%YAML:1.0` header is accepted); InputError otherwise."""
    path = Path(path)
    text = read_text(path, "calibration file")
    text = _OPENCV_DIRECTIVE.sub("", text, count=1)
    # OpenCV-written matrices carry a "!!opencv-matrix" tag that safe_load rejects; the mapping under it is plain.
    text = text.replace("!!opencv-matrix", "")
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a mapping of calibration fields, got {type(doc).__name__}")
    return doc


def require(doc: Mapping[str, Any], key: str, path: str | Path) -> Any:
    """`doc[key]`, or an InputError saying the field is missing."""
    if key not in doc or doc[key] is None:
        raise InputError(f"{path}: missing field '{key}'")
    return doc[key]


def require_float(doc: Mapping[str, Any], key: str, path: str | Path, positive: bool = False) -> float:
    """A finite number field (optionally > 0)."""
    value = require(doc, key, path)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{path}: field '{key}' must be a number, got {value!r}") from None
    if not np.isfinite(number) or (positive and number <= 0):
        raise InputError(
            f"{path}: field '{key}' must be a {'positive' if positive else 'finite'} number, got {value!r}"
        )
    return number


def require_str(doc: Mapping[str, Any], key: str, path: str | Path) -> str:
    """A string field."""
    value = require(doc, key, path)
    if not isinstance(value, str):
        raise InputError(f"{path}: field '{key}' must be a string, got {value!r}")
    return value


def require_numbers(doc: Mapping[str, Any], key: str, path: str | Path, count: int | None = None) -> np.ndarray:
    """A flat list of finite numbers (of length `count` when given), as a float array."""
    value = require(doc, key, path)
    try:
        values = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{path}: field '{key}' must be a list of numbers, got {value!r}") from None
    if values.ndim != 1 or (count is not None and values.size != count):
        want = f"{count} numbers" if count is not None else "a flat list of numbers"
        raise InputError(f"{path}: field '{key}' must be {want}, got {value!r}")
    if not np.all(np.isfinite(values)):
        raise InputError(f"{path}: field '{key}' holds NaN or inf")
    return values


def require_matrix(doc: Mapping[str, Any], key: str, path: str | Path) -> np.ndarray:
    """A matrix field, either EuRoC/OpenCV style `{rows, cols, data: [...]}` or a list of rows (Kalibr)."""
    value = require(doc, key, path)
    if isinstance(value, Mapping):
        rows, cols = (require(value, k, f"{path}: field '{key}'") for k in ("rows", "cols"))
        data = require_numbers(value, "data", f"{path}: field '{key}'")
        if not isinstance(rows, int) or not isinstance(cols, int) or data.size != rows * cols:
            raise InputError(f"{path}: field '{key}' has rows={rows} cols={cols} but {data.size} data values")
        return data.reshape(rows, cols)
    if isinstance(value, Sequence) and not isinstance(value, str):
        try:
            matrix = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{path}: field '{key}' must be a matrix of numbers") from None
        if matrix.ndim != 2:
            raise InputError(f"{path}: field '{key}' must be a list of rows")
        return matrix
    raise InputError(f"{path}: field '{key}' must be a matrix, got {value!r}")


def fmt_float(value: float) -> str:
    """The shortest text that reads back as exactly `value` (so write -> read round trips are exact).

    Always with a '.' in the mantissa: YAML 1.1 (PyYAML) reads `1e-05` as a string, `1.0e-05` as a float.
    """
    text = repr(float(value))
    if "e" in text and "." not in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def fmt_list(values: Sequence[float] | np.ndarray) -> str:
    """`[a, b, c]` in flow style, each number exact."""
    return "[" + ", ".join(fmt_float(v) for v in np.asarray(values, dtype=float).ravel()) + "]"
