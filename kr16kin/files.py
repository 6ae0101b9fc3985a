"""Input files read safely: a regular file of bounded size, or a one-line :class:`InputError`.

Every reader of a user's file (KRL, path CSV/JSON, cell TOML, meshes) opens it through
:func:`check_input_file`, :func:`read_input_bytes` or :func:`read_input_text`, so that:

* a FIFO, a device (``/dev/zero``), a socket or a folder is refused before anything is read
  (a FIFO would block forever, a device would be read until memory runs out);
* a file larger than its kind's limit is refused by its size, before it is read;
* a missing or unreadable file names the path and the reason, never a traceback.

The limits are per kind of file (:data:`MAX_INPUT_BYTES`), generous for real files (the
largest KRL ``.dat`` of a milling program is a few MB) and small against the machine's memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import InputError

__all__ = ["MAX_INPUT_BYTES", "check_input_file", "read_input_bytes", "read_input_text"]

#: Size limit of an input file [bytes], by kind; ``"default"`` for any other kind.
MAX_INPUT_BYTES: dict[str, int] = {
    "default": 256 * 2**20,
    "krl": 64 * 2**20,
    "path": 256 * 2**20,
    "cell": 16 * 2**20,
    "mesh": 256 * 2**20,
}


def _limit(kind: str, max_bytes: int | None) -> int:
    return int(max_bytes) if max_bytes is not None else MAX_INPUT_BYTES.get(kind, MAX_INPUT_BYTES["default"])


def check_input_file(path: str | os.PathLike[str], *, kind: str = "default", max_bytes: int | None = None,
                     what: str = "input file") -> Path:
    """``path`` as a :class:`Path` if it is an existing regular file within the size limit.

    Args:
        path: the file.
        kind: a key of :data:`MAX_INPUT_BYTES` (``"krl"``, ``"path"``, ``"cell"``, ``"mesh"``).
        max_bytes: overrides the kind's limit.
        what: how the message names the file (``"KRL file"``, ``"path file"``...).

    Raises:
        InputError: missing, not a regular file (folder, FIFO, device, socket), unreadable, or too large.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{what} {str(p)!r} does not exist") from None
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {str(p)!r} is a folder; expected a regular file")
    if not stat.S_ISREG(st.st_mode):
        kind_name = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode)
                     or stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
        raise InputError(f"{what} {str(p)!r} is {kind_name}; expected a regular file")
    limit = _limit(kind, max_bytes)
    if st.st_size > limit:
        raise InputError(f"{what} {str(p)!r} is {st.st_size} bytes; at most {limit} are read")
    return p


def read_input_bytes(path: str | os.PathLike[str], *, kind: str = "default", max_bytes: int | None = None,
                     what: str = "input file") -> bytes:
    """The bytes of a checked input file (:func:`check_input_file`); at most the limit is read,
    even if the file grows after the check.

    Raises:
        InputError: as :func:`check_input_file`, or the read fails.
    """
    p = check_input_file(path, kind=kind, max_bytes=max_bytes, what=what)
    limit = _limit(kind, max_bytes)
    try:
        # O_NONBLOCK: a file swapped for a FIFO between the check and the open does not block
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise InputError(f"{what} {str(p)!r} is not a regular file")
            data = f.read(limit + 1)
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise InputError(f"{what} {str(p)!r} is over {limit} bytes; at most {limit} are read")
    return data


def read_input_text(path: str | os.PathLike[str], *, kind: str = "default", max_bytes: int | None = None,
                    what: str = "input file", encoding: str = "utf-8") -> str:
    """The text of a checked input file, decoded with ``encoding`` (a UTF-8 byte-order mark is dropped).

    Raises:
        InputError: as :func:`read_input_bytes`, or the bytes are not text in ``encoding``
            (naming the line of the first bad byte).
    """
    data = read_input_bytes(path, kind=kind, max_bytes=max_bytes, what=what)
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputError(f"{path}:{line}: not {encoding} text (byte 0x{data[exc.start]:02x}); "
                         f"expected a text file") from None
    return text[1:] if text.startswith("\ufeff") else text
