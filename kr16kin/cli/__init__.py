"""The ``kr16kin`` command line: one module per command group, listed in :data:`COMMANDS`.

Each module defines ``register(subparsers)``, adding its sub-command(s) with a
``func(args) -> int`` default; adding a command is one module and one name in
:data:`COMMANDS`, adding an option to every command that takes a robot is one line in
:func:`kr16kin.cli.common.add_robot_args`. Angles on the command line are radians unless
``--deg``; KUKA XYZABC input (``--kuka``, ``--tool``) is millimetres and degrees.

Errors are messages on stderr with the exit codes of :mod:`kr16kin.cli.exits` (listed by
``--help``), never tracebacks, except for a bug (code 70), which prints one.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import traceback

from .exits import EXIT_CODES_HELP, Exit, exit_code, message

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules, in help order (``kr16kin.cli.<name>``).
COMMANDS = ["basic", "ik", "demo", "errormodel", "view", "program", "plan", "reach", "warmup"]


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the exit-code table's layout."""


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = argparse.ArgumentParser(prog="kr16kin", description="Kinematics and dynamics of 6R arms (KUKA KR 16-2).",
                                     epilog=EXIT_CODES_HELP, formatter_class=_Formatter)
    parser.add_argument("--version", action="version", version=f"kr16kin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    for p in _parsers(parser):
        if p is not parser and not p.epilog:
            p.epilog = EXIT_CODES_HELP
            p.formatter_class = _Formatter
    return parser


def _parsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    """``parser`` and every sub-parser below it."""
    out = [parser]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in dict.fromkeys(action.choices.values()):
                out += _parsers(p)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``kr16kin`` console script; returns the exit code (:class:`kr16kin.cli.exits.Exit`)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return Exit.USAGE
    name = " ".join(x for x in (args.command, getattr(args, "action", None), getattr(args, "view", None)) if x)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # `kr16kin ... | head`: stop quietly
        sys.stderr.close()
        return 141
    except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - every failure becomes a message and a code
        code = exit_code(exc)
        if code == Exit.INTERNAL:
            traceback.print_exc()
            print(f"kr16kin {name}: internal error (a bug in kr16kin; please report it with the traceback above): "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            print(f"kr16kin {name}: error: {message(exc)}", file=sys.stderr)
        return int(code)
