"""The command line's exit codes and how errors become messages (never tracebacks).

One scheme for every command, printed by ``kr16kin --help`` (:data:`EXIT_CODES_HELP`):

====  ===========  ==========================================================================
code  name         meaning
====  ===========  ==========================================================================
0     OK           done
1     NO_RESULT    the command ran and the answer is "no": an unreachable pose, a branch that
                   cannot follow the path, no timing within the limits, a demo output that
                   could not be produced
2     USAGE        the command line is wrong: unknown option, a value out of range, a solver
                   that does not suit the arm
3     INPUT        an input file cannot be read or is invalid (URDF, campaign CSV, model
                   JSON, path file; not UTF-8, a missing column, a mesh that is not a mesh)
4     OUTPUT       an output cannot be written: it is one of the inputs, a folder, in an
                   unwritable place, or exists under ``--no-clobber``; nothing was written
5     ENVIRONMENT  an outside program or service failed (Chromium, the meshcat server)
70    INTERNAL     a bug in kr16kin: the traceback is printed, please report it
130   INTERRUPTED  Ctrl-C (SIGINT): one line, no output left half written
143   TERMINATED   SIGTERM, likewise
====  ===========  ==========================================================================

Library exceptions are mapped by class (:func:`exit_code`); errors raised while an input
file is read are tagged with :class:`InputFileError` by :func:`reading`. Messages use the
command line's words (:func:`cli_words`: ``pass tip=`` becomes ``pass --tip LINK``).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from enum import IntEnum
from pathlib import Path

from ..errors import (BrowserError, InfeasibleTimingError, InputError, KinematicsError, Kr16kinError, OutputError,
                      UnknownSolverError,
                      URDFError, ViewerServerError)

__all__ = ["EXIT_CODES_HELP", "Exit", "InputFileError", "NoResult", "cli_words", "exit_code", "reading"]


class Exit(IntEnum):
    """The exit codes of every ``kr16kin`` command."""

    OK = 0
    NO_RESULT = 1
    USAGE = 2
    INPUT = 3
    OUTPUT = 4
    ENVIRONMENT = 5
    INTERNAL = 70
    INTERRUPTED = 130
    TERMINATED = 143


_MEANING = {
    Exit.OK: "done",
    Exit.NO_RESULT: "no result: unreachable pose, a branch that cannot follow the path, a demo output not produced",
    Exit.USAGE: "invalid command line (option, value, a solver that does not suit the arm)",
    Exit.INPUT: "an input file cannot be read or is invalid (URDF, CSV, JSON, path file)",
    Exit.OUTPUT: "an output cannot be written (an input, a folder, unwritable, exists with --no-clobber); "
                 "nothing written",
    Exit.ENVIRONMENT: "an outside program or service failed (Chromium, meshcat server)",
    Exit.INTERNAL: "a bug in kr16kin (traceback printed; please report it)",
    Exit.INTERRUPTED: "interrupted (Ctrl-C)",
    Exit.TERMINATED: "terminated (SIGTERM)",
}

#: The table appended to ``--help``.
EXIT_CODES_HELP = "exit codes:\n" + "\n".join(f"  {int(c):<4}{_MEANING[c]}" for c in Exit)


class InputFileError(Kr16kinError):
    """An input file of a command could not be used (exit code :attr:`Exit.INPUT`)."""


class NoResult(Kr16kinError):
    """The command ran and its answer is negative (exit code :attr:`Exit.NO_RESULT`)."""


def _decode_message(exc: UnicodeDecodeError) -> str:
    return (f"not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}); "
            "save it as UTF-8 (Excel: 'CSV UTF-8')")


@contextmanager
def reading(path: str | Path, what: str) -> Iterator[None]:
    """Tag every failure while reading input ``path`` (a ``what``: "URDF", "campaign", ...) as an input error.

    Raises:
        InputFileError: with the file's name and the reason, for a :class:`Kr16kinError`, an
            ``OSError`` or a ``UnicodeDecodeError`` raised inside the block.
    """
    try:
        yield
    except InputFileError:
        raise
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{what} {path}: {_decode_message(exc)}") from None
    except OSError as exc:
        raise InputFileError(f"{what} {path}: cannot read it ({exc.strerror or exc})") from None
    except Kr16kinError as exc:  # URDFError, InputError, SceneError, ...: the file is what is wrong
        text = str(exc)
        raise InputFileError(text if str(path) in text else f"{what} {path}: {text}") from None


def exit_code(exc: BaseException) -> Exit:
    """The exit code of an exception raised by a command."""
    if isinstance(exc, KeyboardInterrupt):
        return Exit.INTERRUPTED
    if isinstance(exc, (NoResult, InfeasibleTimingError)):  # no timing of the path respects the limits
        return Exit.NO_RESULT
    if isinstance(exc, InputFileError):
        return Exit.INPUT
    if isinstance(exc, OutputError):
        return Exit.OUTPUT
    if isinstance(exc, (BrowserError, ViewerServerError)):
        return Exit.ENVIRONMENT
    if isinstance(exc, UnicodeDecodeError):
        return Exit.INPUT
    if isinstance(exc, (InputError, URDFError, KinematicsError, UnknownSolverError)):
        return Exit.USAGE
    if isinstance(exc, Kr16kinError):
        return Exit.USAGE
    if isinstance(exc, OSError):
        return Exit.ENVIRONMENT
    return Exit.INTERNAL


#: Library keywords -> the options that set them.
_WORDS = [
    (re.compile(r"\bpass tip=(?!\w)"), "pass --tip LINK"),
    (re.compile(r"\bpass base=(?!\w)"), "pass --base LINK"),
    (re.compile(r"\bsolver=\"(\w+)\""), r"--solver \1"),
    (re.compile(r"\bq_seed="), "--seed "),
]


def cli_words(message: str) -> str:
    """``message`` with the library's keyword names replaced by the command line's options."""
    for pattern, repl in _WORDS:
        message = pattern.sub(repl, message)
    return message


#: A library's source location in a message (``/build/coal/src/mesh_loader/assimp.cpp:123``).
_SOURCE = re.compile(r"(?:\S*/)?[\w.\-]+\.(?:c|cc|cpp|cxx|h|hh|hpp|hxx)(?::\d+)?\b")


def one_line(text: str) -> str:
    """``text`` on one line: its lines joined with ``"; "``, library source paths dropped."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    kept = [ln for ln in lines if not ln.startswith(("From file:", "in function:", "at line:"))]
    return _SOURCE.sub("(library source)", "; ".join(kept or lines))


def message(exc: BaseException) -> str:
    """The one-line message printed for ``exc``."""
    if isinstance(exc, UnicodeDecodeError):
        return _decode_message(exc)
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    if isinstance(exc, OSError) and not isinstance(exc, Kr16kinError):
        where = f"{exc.filename}: " if exc.filename else ""
        return one_line(f"{where}{exc.strerror or exc}")
    return one_line(cli_words(str(exc)))
