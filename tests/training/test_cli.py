"""`vio train` flags reach the training configuration (without training anything)."""

from __future__ import annotations

import argparse

import pytest

from mdvio.training.config import get_config
from mdvio.vio.commands.train import add_arguments, config_from_args


def _parse(*flags: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(flags))


def test_flags_override_the_named_config_and_absent_flags_keep_it():
    cfg = config_from_args(_parse("--config", "quick", "--reweight-power", "0.5", "--epochs", "3", "--seed", "7"))
    assert (cfg.reweight_power, cfg.epochs, cfg.seed, cfg.reweight) == (0.5, 3, 7, True)
    assert cfg.lr0 == get_config("quick").lr0  # not given, so the config's
    assert config_from_args(_parse("--config", "quick", "--no-reweight")).reweight is False
    assert config_from_args(_parse("--config", "quick")) == get_config("quick")


def test_a_weight_power_outside_its_range_is_refused():
    with pytest.raises(ValueError, match="reweight_power"):
        config_from_args(_parse("--config", "quick", "--reweight-power", "-1"))
