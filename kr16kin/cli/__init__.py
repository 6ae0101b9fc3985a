"""The ``kr16kin`` command line: one module per command group, listed in :data:`COMMANDS`.

Each module defines ``register(subparsers)``, adding its sub-command(s) with a
``func(args) -> int`` default; adding a command is one module and one name in
:data:`COMMANDS`, adding an option to every command that takes a robot is one line in
:func:`kr16kin.cli.common.add_robot_args`. Angles on the command line are radians unless
``--deg``; KUKA XYZABC input (``--kuka``, ``--tool``) is millimetres and degrees.

Errors are messages on stderr with the exit codes of :mod:`kr16kin.cli.exits` (listed by
``--help``), never tracebacks, except for a bug (code 70), which prints one. Ctrl-C is
handled from the first import on (:mod:`kr16kin.cli.interrupts`): exit 130 and one line.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
import traceback
import typing
from pathlib import Path

from .. import __version__
from . import interrupts

_SCRIPT = Path(sys.argv[0]).name == "kr16kin" or sys.argv[0].endswith("kr16kin/__main__.py")
if _SCRIPT:  # the console script: Ctrl-C during the imports below is handled too
    interrupts.install()

from .exits import EXIT_CODES_HELP, Exit, exit_code, message  # noqa: E402

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules, in help order (``kr16kin.cli.<name>``), each with the commands it adds. A run
#: imports only the module of its command (a command module loads what that command needs; all of them
#: together cost about a second at every start); ``--help``, no command or an unknown one import all.
COMMANDS: dict[str, tuple[str, ...]] = {
    "basic": ("info", "fk"), "ik": ("ik",), "demo": ("demo",), "errormodel": ("errormodel",), "view": ("view",),
    "program": ("program",), "plan": ("plan",), "reach": ("reach",), "warmup": ("warmup",)}


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the exit-code table's layout."""


class _Parser(argparse.ArgumentParser):
    """A usage error is one line on stderr (the option, what was expected, where to look), exit 2."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(Exit.USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _command_of(argv: typing.Sequence[str]) -> str | None:
    """The command ``argv`` runs (its first word; the top level has no option that takes a value), when it
    names one and no top-level help or version is asked before it; else None (every module is needed)."""
    for word in argv:
        if word.startswith("-"):
            return None
        return word if any(word in cmds for cmds in COMMANDS.values()) else None
    return None


def build_parser(argv: typing.Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or with ``argv`` (the arguments to parse) of only the command it runs."""
    only = None if argv is None else _command_of(argv)
    parser = _Parser(prog="kr16kin", description="Kinematics and dynamics of 6R arms (KUKA KR 16-2).",
                                     epilog=EXIT_CODES_HELP, formatter_class=_Formatter)
    parser.add_argument("--version", action="version", version=f"kr16kin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, commands in COMMANDS.items():
        if only is None or only in commands:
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
    if _SCRIPT:
        interrupts.reset()
        return _main(argv)
    if threading.current_thread() is not threading.main_thread():  # signals are the main thread's
        interrupts.reset()
        return _main(argv)
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    interrupts.reset()
    interrupts.install()
    try:
        return _main(argv)
    finally:  # called in-process (tests, scripts): the caller's handlers again
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _main(argv: list[str] | None) -> int:
    name = "kr16kin"
    try:
        parser = build_parser(sys.argv[1:] if argv is None else argv)
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return Exit.USAGE
        name = " ".join(x for x in (args.command, getattr(args, "action", None), getattr(args, "view", None)) if x)
        return _finish(name, int(args.func(args) or 0))
    except BrokenPipeError:  # `kr16kin ... | head`: stop quietly
        sys.stderr.close()
        return 141
    except SystemExit:  # argparse: usage errors (2), --help (0)
        if interrupts.requested():
            return _finish(name, 0)
        raise
    except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - every failure becomes a message and a code
        if interrupts.requested():  # whatever a kernel or a library made of the signal
            return _finish(name, 0)
        code = exit_code(exc)
        if code == Exit.INTERNAL:
            traceback.print_exc()
            print(f"kr16kin {name}: internal error (a bug in kr16kin; please report it with the traceback above): "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            print(f"kr16kin {name}: error: {message(exc)}", file=sys.stderr)
        return int(code)


def _finish(name: str, code: int) -> int:
    """``code``, or the exit status of a signal received meanwhile (with its one line)."""
    if not interrupts.requested():
        return code
    status, what = interrupts.exit_status()
    print(f"{'kr16kin ' if name != 'kr16kin' else ''}{name}: {what}", file=sys.stderr)
    return status
