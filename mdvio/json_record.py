"""Dataclasses as JSON records: a file's layout is defined once, by its dataclasses, and written, read back and
described (JSON Schema) from that one definition.

Supported field types: bool, int, float, str, None, `X | None`, unions of record types, `list[X]`,
`dict[str, X]`, `Any` and nested dataclasses. A field whose metadata is `omitted()` is left out of the JSON
while it is None (sections that only some runs have); every other field is always written, None as null.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar, Union

import numpy as np

OMIT_WHEN_NONE = "omit_when_none"
DOC = "doc"

Record = TypeVar("Record")


def omitted(doc: str = "") -> dict[str, Any]:
    """Field metadata of a field left out of the JSON while None: `field(default=None, metadata=omitted(...))`."""
    return {OMIT_WHEN_NONE: True, DOC: doc}


def doc(text: str) -> dict[str, Any]:
    """Field metadata with a description for the schema: `field(metadata=doc(...))`."""
    return {DOC: text}


def to_json(value: Any) -> Any:
    """`value` as JSON-ready data: records become dicts in field order, numpy scalars and paths plain values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: to_json(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if not (f.metadata.get(OMIT_WHEN_NONE) and getattr(value, f.name) is None)
        }
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def from_json(cls: type[Record], data: Any) -> Record:
    """The record of type `cls` that `data` (parsed JSON) holds; keys the record does not define are ignored
    (files written by a later version).

    Raises:
        ValueError: when a required field is missing or a value has the wrong type.
    """
    return typing.cast(Record, _parse(cls, data, cls.__name__))


def _parse(tp: Any, data: Any, where: str) -> Any:
    if tp is Any:
        return data
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        options = typing.get_args(tp)
        if data is None and type(None) in options:
            return None
        errors = []
        for option in (o for o in options if o is not type(None)):
            try:
                return _parse(option, data, where)
            except ValueError as err:
                errors.append(str(err))
        raise ValueError("; ".join(errors))
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected an object, got {type(data).__name__}")
        hints = typing.get_type_hints(tp)
        values = {}
        for f in dataclasses.fields(tp):
            if f.name in data:
                values[f.name] = _parse(hints[f.name], data[f.name], f"{where}.{f.name}")
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"{where}: missing {f.name!r}")
        return tp(**values)
    if origin is list:
        if not isinstance(data, list):
            raise ValueError(f"{where}: expected a list, got {type(data).__name__}")
        (item,) = typing.get_args(tp)
        return [_parse(item, v, f"{where}[{i}]") for i, v in enumerate(data)]
    if origin is dict or tp is dict:
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected an object, got {type(data).__name__}")
        item = typing.get_args(tp)[1] if typing.get_args(tp) else Any
        return {k: _parse(item, v, f"{where}.{k}") for k, v in data.items()}
    if tp is float and isinstance(data, int | float) and not isinstance(data, bool):
        return float(data)
    if tp is type(None) and data is None:
        return None
    if tp in (bool, int, str) and type(data) is tp:
        return data
    raise ValueError(f"{where}: expected {getattr(tp, '__name__', tp)}, got {type(data).__name__}")


def json_schema(cls: type, title: str) -> dict:
    """The JSON Schema (draft 2020-12) of the record type `cls`: each record a `$defs` entry."""
    defs: dict[str, dict] = {}
    root = _schema(cls, defs)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, **root, "$defs": defs}


_PRIMITIVES = {bool: "boolean", int: "integer", float: "number", str: "string", type(None): "null"}


def _schema(tp: Any, defs: dict[str, dict]) -> dict:
    if tp is Any:
        return {}
    if tp in _PRIMITIVES:
        return {"type": _PRIMITIVES[tp]}
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        return {"anyOf": [_schema(o, defs) for o in typing.get_args(tp)]}
    if origin is list:
        return {"type": "array", "items": _schema(typing.get_args(tp)[0], defs)}
    if origin is dict or tp is dict:
        args = typing.get_args(tp)
        return {"type": "object", "additionalProperties": _schema(args[1], defs) if args else {}}
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        name = tp.__name__
        if name not in defs:
            defs[name] = {}  # placeholder: a record may refer to itself
            hints = typing.get_type_hints(tp)
            properties = {}
            for f in dataclasses.fields(tp):
                prop = _schema(hints[f.name], defs)
                if f.metadata.get(DOC):
                    prop = {"description": f.metadata[DOC], **prop}
                properties[f.name] = prop
            required = [f.name for f in dataclasses.fields(tp) if not f.metadata.get(OMIT_WHEN_NONE)]
            doc = (tp.__doc__ or "").strip().split("\n\n")[0]
            defs[name] = {
                "description": " ".join(doc.split()),
                "type": "object",
                "properties": properties,
                "required": required,
                "additionalProperties": False,
            }
        return {"$ref": f"#/$defs/{name}"}
    raise TypeError(f"no JSON schema for {tp!r}")
