"""`vio config --show`: print the built-in configuration (or a file's effective one) as commented YAML."""

from __future__ import annotations

import argparse

HELP = "Show the pipeline configuration (built-in default, optionally overridden by a YAML file)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio config`."""
    parser.add_argument("--show", action="store_true", help="print the configuration as YAML (the default action)")
    parser.add_argument("--config", default=None, help="YAML file whose overrides to apply before printing")


def run(args: argparse.Namespace) -> int:
    """Print the effective configuration."""
    from mdvio.vio.config import config_to_yaml, load_config  # the sub-packages' configs load only when asked for

    print(config_to_yaml(load_config(args.config)), end="")
    return 0
