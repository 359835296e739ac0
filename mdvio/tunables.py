"""Config fields that carry their own documentation and limits, checked whenever a value is set.

A tunable is a field of a `Tunables` dataclass made by `tunable(default, doc, unit=..., gt=..., ...)`: its meaning
and unit are field metadata (what `vio config --show` prints) and its value is checked whenever it is set (built,
`dataclasses.replace`d or assigned), so a value from a YAML file, a flag or Python code is refused with the
field's name before any run starts. Numbers must be finite and, unless told otherwise, not negative;
a `Literal[...]` field takes one of its values.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, Union

from mdvio.errors import InvalidValueError

_KEY = "tunable"


@dataclass(frozen=True)
class Limits:
    """What a tunable documents and allows: `doc` and `unit` are printed; the bounds and `choices` are checked."""

    doc: str
    unit: str | None = None
    ge: float | None = 0.0  # value >= ge (None: no lower bound)
    gt: float | None = None  # value > gt
    le: float | None = None  # value <= le
    choices: tuple[Any, ...] | None = None  # the allowed values of a string field without a Literal type
    inf_ok: bool = False  # infinity allowed (a bound that then never applies); NaN never is

    def text(self, numeric: bool) -> str:
        """The one-line description `vio config --show` prints: meaning, unit in brackets, then (for a number)
        the values allowed."""
        text = f"{self.doc} [{self.unit}]" if self.unit else self.doc
        if not numeric:
            return text
        bounds = [f"> {self.gt:g}" if self.gt is not None else f">= {self.ge:g}" if self.ge is not None else ""]
        bounds.append(f"<= {self.le:g}" if self.le is not None else "")
        allowed = ", ".join(b for b in bounds if b)
        return f"{text} ({allowed})" if allowed else text


def tunable(
    default: Any,
    doc: str,
    *,
    unit: str | None = None,
    ge: float | None = 0.0,
    gt: float | None = None,
    le: float | None = None,
    choices: tuple[Any, ...] | None = None,
    inf_ok: bool = False,
) -> Any:
    """A dataclass field with a default, its documentation and its limits (see `Limits`)."""
    limits = Limits(doc, unit, None if gt is not None else ge, gt, le, choices, inf_ok)
    return dataclasses.field(default=default, metadata={_KEY: limits})


def section(factory: Any, doc: str) -> Any:
    """A dataclass field holding a sub-section (itself a dataclass of tunables), with its documentation."""
    return dataclasses.field(default_factory=factory, metadata={_KEY: Limits(doc)})


def limits_of(f: dataclasses.Field) -> Limits | None:
    """The documentation and limits of a field made by `tunable` or `section`; None for a plain field."""
    return f.metadata.get(_KEY)


def describe(cls: type, f: dataclasses.Field) -> str:
    """What `vio config --show` prints for field `f` of the dataclass `cls` ("" for a plain field)."""
    limits = limits_of(f)
    if limits is None:
        return ""
    kind, _ = _split_optional(_hints(cls)[f.name])
    return limits.text(kind in (int, float))


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """The resolved field types of `cls` (its annotations are strings under `from __future__ import annotations`)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _split_optional(hint: Any) -> tuple[Any, bool]:
    """`(the type without None, whether None is allowed)` for `X | None` / `Optional[X]`."""
    if typing.get_origin(hint) in (Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0], len(args) < len(typing.get_args(hint))
    return hint, False


def _problem(value: Any, hint: Any, limits: Limits | None) -> str | None:
    """Why `value` does not fit the field's type and limits, or None when it does."""
    kind, optional = _split_optional(hint)
    if value is None:
        return None if optional else "must be given (null is not allowed)"
    if typing.get_origin(kind) is Literal:
        allowed = typing.get_args(kind)
        return None if value in allowed else f"{value!r} is not one of {', '.join(map(str, allowed))}"
    if kind is bool:
        return None if isinstance(value, bool) else f"expected true or false, got {value!r}"
    if kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"expected a number, got {value!r}"
        if kind is int and not isinstance(value, int):
            return f"expected a whole number, got {value!r}"
        if math.isnan(value) or (math.isinf(value) and not (limits is not None and limits.inf_ok)):
            return f"must be a finite number, got {value!r}"
        if limits is not None:
            if limits.gt is not None and not value > limits.gt:
                return f"must be > {limits.gt:g}, got {value!r}"
            if limits.ge is not None and not value >= limits.ge:
                return f"must be >= {limits.ge:g}, got {value!r}"
            if limits.le is not None and not value <= limits.le:
                return f"must be <= {limits.le:g}, got {value!r}"
        return None
    if kind is str:
        if not isinstance(value, str):
            return f"expected a string, got {value!r}"
        if limits is not None and limits.choices is not None and value not in limits.choices:
            return f"{value!r} is not one of {', '.join(map(str, limits.choices))}"
    return None


def _section_path(config: Any, name: str) -> str | None:
    """`section.name` when one of `config`'s sections has a field `name` (a field that moved into it), else None."""
    for f in dataclasses.fields(config):
        sub = getattr(config, f.name, None)  # None: not set yet (in `__init__`)
        if dataclasses.is_dataclass(sub) and name in {g.name for g in dataclasses.fields(sub)}:
            return f"{f.name}.{name}"
    return None


class Tunables:
    """Base of a config dataclass: a field's value is checked against its type and limits whenever it is set, and
    a name that is no field is refused."""

    def __setattr__(self, name: str, value: Any) -> None:
        fields = getattr(self, "__dataclass_fields__", None)
        f = None if fields is None else fields.get(name)
        if f is not None:
            problem = _problem(value, _hints(type(self))[name], limits_of(f))
            if problem is not None:
                raise InvalidValueError(f"{name}: {problem}")
        elif fields is not None:
            # set, a misspelt name or one that moved into a section would be a value nothing reads
            moved = _section_path(self, name)
            raise AttributeError(f"{type(self).__name__} has no field {name!r}" + (f": it is {moved}" if moved else ""))
        object.__setattr__(self, name, value)


Config = TypeVar("Config", bound=Tunables)  # a dataclass subclass (mypy cannot see that from the bound)


def replaced(config: Config, **sections: dict[str, object]) -> Config:
    """A copy of the sectioned `config` with fields of the named sections changed (and validated again):
    `replaced(backend_config, window={"lag_s": 4.0})`."""
    changes = {name: dataclasses.replace(getattr(config, name), **values) for name, values in sections.items()}
    return dataclasses.replace(config, **changes)  # type: ignore[type-var]
