"""The ``dhscope`` command: one subcommand per module, errors as one line.

Every subcommand module has ``add_parser(subparsers)`` (which sets ``run``) and
``run(args) -> int``. Bad input (:class:`identify.errors.InputError`) is printed
as ``dhscope: <source>: <problem>`` with exit status 2 and no traceback.

Start-up is kept small: building the parser imports the subcommand modules, whose
top level holds only argument definitions (no numpy, scipy, pyarrow or viser), so
``dhscope --help`` and argument errors answer in ~50 ms; ``run`` imports what the
chosen path needs. ``tests/test_cli.py`` checks that ``--help`` imports no numpy.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Iterable, Sequence
from typing import Any, NoReturn, TypeVar, overload

from dhscope import __version__
from dhscope.identify.errors import InputError

SUBCOMMANDS = (
    "dhscope.app.cmd_identify",
    "dhscope.app.cmd_simulate",
    "dhscope.app.cmd_serve",
    "dhscope.app.cmd_plan",
    "dhscope.app.cmd_export_html",
    "dhscope.app.cmd_compare",
)
"""Modules providing subcommands, in help order."""

EXIT_BAD_INPUT = 2
"""Exit status for bad input (the same as argparse's for bad options)."""

_NEGATIVE_VALUE = re.compile(r"-\.?\d")
"""A token that starts like a negative number (``-23,31,...``, ``-.5``). No option of
dhscope starts with a digit, so after an option that takes a value it is the value."""

BLAS_THREADS_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Set to 1 for the command's process (unless the user set them) before numpy loads:
dhscope's linear algebra is 3x3 eigenproblems and (3 x 32k) products, too small for
BLAS threads, whose spinning cost 0.5-2 s of CPU per 7 x 200k identification under
load (0.05 s with one thread) and competes with the readers' and fits' own threads."""

_ARGUMENT_ERROR = re.compile(r"argument (?:\S+/)?(\S+): (must .*)", re.DOTALL)
"""argparse's ``argument -o/--out: must ...``, said as ``--out must ...``."""

_Namespace = TypeVar("_Namespace")
"""The namespace a caller passes to fill (argparse's own typing)."""


class DhscopeParser(argparse.ArgumentParser):
    """argparse, with two habits of people typing numbers.

    - ``--home -23,31,0`` is taken as ``--home=-23,31,0``: argparse would read the
      value as an unknown option ("expected one argument").
    - A value refused by :func:`app.options.number` is reported as
      ``--angle-tol must be positive, got -5 deg``, the flag first.
    - An argument error is one line (as bad input is), pointing to ``--help`` instead of
      repeating the usage.
    """

    # The overloads are argparse's own (typeshed's), so that this override matches them.
    @overload
    def parse_known_args(
        self, args: Iterable[str] | None = None, namespace: None = None
    ) -> tuple[argparse.Namespace, list[str]]: ...

    @overload
    def parse_known_args(
        self, args: Iterable[str] | None, namespace: _Namespace
    ) -> tuple[_Namespace, list[str]]: ...

    @overload
    def parse_known_args(self, *, namespace: _Namespace) -> tuple[_Namespace, list[str]]: ...

    def parse_known_args(
        self, args: Iterable[str] | None = None, namespace: Any = None
    ) -> tuple[Any, list[str]]:
        argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(join_negative_values(argv, self), namespace)

    def error(self, message: str) -> NoReturn:
        match = _ARGUMENT_ERROR.fullmatch(message)
        if match:
            message = f"{match[1]} {match[2]}"
        message = " ".join(message.split())  # one line, whatever argparse composed
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Option strings that take exactly one value, in the parser and its subcommands."""
    out: set[str] = set()
    for action in parser._actions:  # argparse has no public walk of its actions
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out |= value_options(sub)
        elif action.option_strings and action.nargs is None:
            out.update(action.option_strings)
    return out


def join_negative_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``["--home", "-23,31"]`` -> ``["--home=-23,31"]`` for options taking a value."""
    takes_value = value_options(parser)
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        if token == "--":  # everything after it is positional already
            out += argv[i:]
            break
        following = argv[i + 1] if i + 1 < len(argv) else ""
        if token in takes_value and _NEGATIVE_VALUE.match(following):
            out.append(f"{token}={following}")
            i += 2
        else:
            out.append(token)
            i += 1
    return out


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand that is installed."""
    parser = DhscopeParser(
        prog="dhscope",
        description="Identify standard Denavit-Hartenberg parameters from joint recordings, "
        "and inspect the identification in a 3D web viewer.",
    )
    parser.add_argument(
        "--version", action="version", version=f"dhscope {__version__}", help="print the version"
    )
    subparsers = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", help="one of:"
    )
    for name in SUBCOMMANDS:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    for variable in BLAS_THREADS_VARIABLES:
        os.environ.setdefault(variable, "1")
    parser = build_parser()
    if not (sys.argv[1:] if argv is None else argv):
        parser.print_help(sys.stderr)  # a bare `dhscope`: what it can do
        return EXIT_BAD_INPUT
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
