"""The `vio` command: parses flags, dispatches to a sub-command module, turns user errors into one line.

Exit codes: 0 done, 2 a refused input or an unwritable output (`MdvioError`, or an OSError about a named file),
3 a run that ended without a usable estimate (`EstimateFailedError`), 130 interrupted."""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import signal
import sys
from collections.abc import Sequence
from types import ModuleType

from mdvio import __version__
from mdvio.errors import MdvioError
from mdvio.vio import commands as _commands
from mdvio.vio.interrupts import raise_interrupt


def _command_modules() -> dict[str, ModuleType]:
    """Every module in `vio.commands`, keyed by command name (module `train_teacher` -> `train-teacher`)."""
    found: dict[str, ModuleType] = {}
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        found[info.name.replace("_", "-")] = importlib.import_module(f"mdvio.vio.commands.{info.name}")
    return found


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with one sub-parser per command."""
    parser = argparse.ArgumentParser(prog="vio", description="mdvio: visual-inertial odometry with MD-Net.")
    parser.add_argument("--version", action="version", version=f"mdvio {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="also print the info log (what each stage did)")
    # the flag is accepted after the command too; SUPPRESS keeps the sub-parser from resetting the global one
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="command", metavar="<command>")
    for name, module in _command_modules().items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP, parents=[verbose])
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def configure_logging(verbose: bool) -> None:
    """Warnings (one line each, as the message) by default; `--verbose` adds the info lines with their source.
    A no-op when logging is already configured (a caller's own set-up, pytest's capture)."""
    if verbose:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    else:
        logging.basicConfig(level=logging.WARNING, format="%(message)s")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `vio` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    if argv is None:  # the console script, not a call from Python: SIGTERM stops a command like Ctrl-C does
        signal.signal(signal.SIGTERM, raise_interrupt)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except MdvioError as err:
        print(f"vio {args.command}: error: {err}", file=sys.stderr)
        return err.exit_code
    except OSError as err:
        if err.filename is None:  # not about a file the user named or one we write: a bug, keep its traceback
            raise
        print(f"vio {args.command}: error: {err.filename}: {err.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vio {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
