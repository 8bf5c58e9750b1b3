"""The ``dhscope`` command: one subcommand per module, errors as one line.

Every subcommand module has ``add_parser(subparsers)`` (which sets ``run``) and
``run(args) -> int``. Bad input (:class:`identify.errors.InputError`) is printed
as ``dhscope: <source>: <problem>`` with exit status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from dhscope.identify.errors import InputError

SUBCOMMANDS = (
    "dhscope.app.cmd_identify",
    "dhscope.app.cmd_simulate",
    "dhscope.app.cmd_serve",
    "dhscope.app.cmd_plan",
)
"""Modules providing subcommands, in help order."""

EXIT_BAD_INPUT = 2
"""Exit status for bad input (the same as argparse's for bad options)."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand that is installed."""
    parser = argparse.ArgumentParser(
        prog="dhscope",
        description="Identify standard Denavit-Hartenberg parameters from joint recordings, "
        "and inspect the identification in a 3D web viewer.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except InputError as exc:
        print(f"dhscope: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        # Output paths and the like: still the user's input, still one line.
        print(f"dhscope: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
