"""Dataclass records to JSON and back, and their JSON Schema: optional sections left out, types checked on read."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import jsonschema
import numpy as np
import pytest

from mdvio.json_record import doc, from_json, json_schema, omitted, to_json


@dataclass
class Leaf:
    """A leaf."""

    x: float
    n: int = field(metadata=doc("a count"))


@dataclass
class Other:
    """The other kind of leaf."""

    error: str


@dataclass
class Root:
    """A root record."""

    name: str
    leaves: list[Leaf]
    by_name: dict[str, Leaf]
    either: Leaf | Other
    maybe: float | None = None
    section: Leaf | None = field(default=None, metadata=omitted("only some runs"))
    free: dict[str, Any] = field(default_factory=dict)


def _root() -> Root:
    return Root("r", [Leaf(1.5, 2)], {"a": Leaf(0.0, 0)}, Other("too short"), maybe=None, free={"k": [1, 2]})


def test_omitted_sections_are_left_out_and_nulls_are_written():
    data = to_json(_root())
    assert list(data) == ["name", "leaves", "by_name", "either", "maybe", "free"]  # field order, no "section"
    assert data["maybe"] is None and data["either"] == {"error": "too short"}
    assert to_json(Root("r", [], {}, Leaf(1.0, 1), section=Leaf(2.0, 3)))["section"] == {"x": 2.0, "n": 3}


def test_round_trip_gives_the_same_record():
    root = _root()
    assert from_json(Root, to_json(root)) == root
    with_section = Root("r", [], {}, Leaf(1.0, 1), 0.5, Leaf(2.0, 3))
    assert from_json(Root, to_json(with_section)) == with_section


def test_numpy_values_become_plain_json():
    assert to_json({"a": np.float32(0.5), "b": np.arange(3), "c": np.int64(4)}) == {"a": 0.5, "b": [0, 1, 2], "c": 4}


def test_reading_checks_types_and_required_fields_but_ignores_unknown_keys():
    good = to_json(_root()) | {"added_later": 1}
    assert from_json(Root, good) == _root()
    assert from_json(Leaf, {"x": 1, "n": 2}) == Leaf(1.0, 2)  # an integral float is written as an int
    with pytest.raises(ValueError, match="missing 'n'"):
        from_json(Leaf, {"x": 1.0})
    with pytest.raises(ValueError, match=r"Leaf.n: expected int, got str"):
        from_json(Leaf, {"x": 1.0, "n": "2"})
    with pytest.raises(ValueError, match="either.x: expected float, got bool"):  # a bool is no number here
        from_json(Root, good | {"either": {"x": True, "n": 1}})
    with pytest.raises(ValueError, match="expected a list"):
        from_json(Root, good | {"leaves": {}})


def test_schema_accepts_what_is_written_and_refuses_what_is_not():
    schema = json_schema(Root, "root")
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(to_json(_root()), schema)
    assert schema["$defs"]["Leaf"]["properties"]["n"]["description"] == "a count"
    assert "section" not in schema["$defs"]["Root"]["required"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(to_json(_root()) | {"either": {"x": "one", "n": 1}}, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({k: v for k, v in to_json(_root()).items() if k != "name"}, schema)
