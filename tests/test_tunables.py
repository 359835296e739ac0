"""A tunables dataclass checks what is set on it: values against their limits, names against its fields."""

from __future__ import annotations

import copy
import pickle

import pytest

from mdvio.backend.config import BackendConfig
from mdvio.errors import InvalidValueError


def test_a_name_that_is_no_field_is_refused_and_a_sections_field_is_named():
    config = BackendConfig()
    # set, it would be a value nothing reads: the old flat name of a field now in a section, or a typo
    with pytest.raises(AttributeError, match="BackendConfig has no field 'lag_s': it is window.lag_s"):
        config.lag_s = 3.0
    with pytest.raises(AttributeError, match="WindowConfig has no field 'lag'$"):
        config.window.lag = 3.0
    assert not hasattr(config, "lag_s") and not hasattr(config.window, "lag")


def test_fields_are_still_set_checked_copied_and_pickled():
    config = BackendConfig()
    config.window.lag_s = 3.0
    with pytest.raises(InvalidValueError, match="lag_s: must be > 0"):
        config.window.lag_s = 0.0
    assert copy.deepcopy(config) == config and pickle.loads(pickle.dumps(config)) == config
    assert config.window.lag_s == 3.0
