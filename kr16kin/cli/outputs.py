"""Outputs of a command: checked before the computation, written atomically, never over an input.

A command declares every file (or folder) it will write in an :class:`OutputPlan` *before*
it computes anything. Each declaration is checked at once:

* the output must not be one of the inputs, nor another output (paths compared resolved,
  so ``./a.csv``, ``a.csv`` and a symlink to it are the same file);
* it must not be a folder (for a file), nor a device or other non-regular file;
* its folder must exist and be writable: a temporary file is created there now
  (``.<name>.kr16kin-XXXX<suffix>``, same suffix so that writers choosing a format by the
  extension, matplotlib for one, see the right one), which proves it and reserves it;
* with ``--no-clobber`` an existing output (a non-empty output folder) is refused.

The command then writes into the temporary files (:attr:`PlannedFile.tmp`) and calls
:meth:`OutputPlan.commit`, which renames them into place all or none (``os.replace``: atomic
on one file system; the old files set aside first and restored if any rename fails) and returns
``wrote X`` / ``replaced X`` lines: an existing file is replaced, and said so. If anything fails before the commit, the temporary files (and a folder the
plan created) are removed: an error leaves no partial output. A folder output
(:meth:`OutputPlan.folder`) is written into a staging folder inside it and its files are
renamed into place at the commit.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import OutputError
from .interrupts import critical

__all__ = ["OutputPlan", "PlannedFile", "PlannedFolder", "swap_folder"]

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap the paths ``a`` and ``b`` in one atomic step (Linux ``renameat2(RENAME_EXCHANGE)``);
    False where the system or the file system does not offer it."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def swap_folder(new: Path, target: Path) -> None:
    """Put folder ``new`` at ``target``; an existing ``target`` ends up at ``new`` (for the caller
    to delete). With an atomic exchange ``target`` holds the old folder or the new one at every
    moment, whole; without one (another system), the old folder is renamed aside first (both
    stay whole, ``target`` is missing between the two renames).

    Raises:
        OSError: a rename failed (nothing moved).
    """
    if not target.exists():
        os.rename(new, target)  # also over an empty folder created meanwhile
        return
    if _exchange(new, target):
        return
    aside = new.with_name(new.name + ".old")
    os.rename(target, aside)
    try:
        os.rename(new, target)
    except OSError:
        os.rename(aside, target)
        raise
    os.rename(aside, new)


def _resolve(path: str | os.PathLike) -> Path:
    return Path(path).expanduser().resolve()


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@dataclass
class PlannedFile:
    """One output file: ``target`` (as given), ``path`` (resolved), ``tmp`` (write here)."""

    target: str
    path: Path
    tmp: Path
    existed: bool

    def __fspath__(self) -> str:
        return str(self.tmp)


@dataclass
class PlannedFolder:
    """One output folder: files are written into ``staging`` and renamed into ``path`` at the commit."""

    target: str
    path: Path
    staging: Path
    created: list[Path] = field(default_factory=list)  # folders this plan made (removed on abort)

    def file(self, name: str) -> Path:
        """Where to write the folder's file ``name`` now (inside the staging folder)."""
        return self.staging / name


class OutputPlan:
    """Every output of one command run; use as a context manager so that a failure aborts it.

    Args:
        inputs: the command's input files (``None`` entries ignored).
        no_clobber: refuse outputs that exist (and non-empty output folders).
    """

    def __init__(self, inputs: Iterable[str | os.PathLike | None] = (), *, no_clobber: bool = False) -> None:
        self.inputs = {_resolve(p): str(p) for p in inputs if p is not None and str(p) != ""}
        self.no_clobber = no_clobber
        self.files: list[PlannedFile] = []
        self.folders: list[PlannedFolder] = []
        self._owners: dict[Path, str] = {}
        self._done = False

    # ------------------------------------------------------------------ declaring

    def claim(self, target: str | os.PathLike, option: str) -> Path:
        """Reserve output ``target`` (set by ``option``) and return it resolved; for outputs this plan
        does not write itself (a store written by workers).

        Raises:
            OutputError: empty, one of the inputs, or already claimed by another option.
        """
        text = str(target)
        if not text.strip():
            raise OutputError(text, f"empty output name ({option})")
        path = _resolve(target)
        if path in self.inputs:
            raise OutputError(text, f"is also an input ({self.inputs[path]}); refusing to overwrite it "
                                    f"({option}: choose another name)")
        if path in self._owners:
            raise OutputError(text, f"is given for two outputs ({self._owners[path]} and {option})")
        self._owners[path] = option
        return path

    def file(self, target: str | os.PathLike, option: str = "-o") -> PlannedFile:
        """Declare output file ``target`` (set by ``option``, named in messages) and check it now.

        Raises:
            OutputError: it is an input or another output, a folder or not a regular file, its
                folder is missing or not writable, or it exists under ``no_clobber``.
        """
        path = self.claim(target, option)
        text = str(target)
        if path.is_dir():
            raise OutputError(text, f"is a folder; {option} needs a file name")
        existed = path.exists()
        if existed and not stat.S_ISREG(path.stat().st_mode):
            raise OutputError(text, "exists and is not a regular file")
        if existed and self.no_clobber:
            raise OutputError(text, "exists (--no-clobber); nothing written")
        parent = path.parent
        if not parent.is_dir():
            raise OutputError(text, f"folder {parent} does not exist")
        try:
            fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{path.stem}.kr16kin-", suffix=path.suffix)
        except OSError as exc:
            raise OutputError(text, f"cannot write in {parent} ({exc.strerror or exc})") from None
        os.close(fd)
        pf = PlannedFile(text, path, Path(tmp), existed)
        self.files.append(pf)
        return pf

    def folder(self, target: str | os.PathLike, option: str = "-o") -> PlannedFolder:
        """Declare output folder ``target``; create it (and missing parents) now if needed.

        Raises:
            OutputError: it is a file, it or a parent cannot be created or written, or it is not
                empty under ``no_clobber``.
        """
        path = self.claim(target, option)
        text = str(target)
        if path.exists() and not path.is_dir():
            raise OutputError(text, f"exists and is not a folder; {option} needs a folder")
        if path.is_dir() and self.no_clobber and any(path.iterdir()):
            raise OutputError(text, "exists and is not empty (--no-clobber); nothing written")
        created = [p for p in (path, *path.parents) if not p.exists()][::-1]
        for p in created:
            if p.parent.exists() and not p.parent.is_dir():
                raise OutputError(text, f"{p.parent} is not a folder")
        try:
            path.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(dir=path, prefix=".kr16kin-staging-"))
        except OSError as exc:
            self._remove_created(created)
            raise OutputError(text, f"cannot write in {path} ({exc.strerror or exc})") from None
        pf = PlannedFolder(text, path, staging, created)
        self.folders.append(pf)
        return pf

    # ------------------------------------------------------------------ ending

    def commit(self) -> list[str]:
        """Put every written output in place; ``["wrote X", "replaced Y", ...]``.

        The files are committed as one unit (a KRL ``.src`` and its ``.dat``, a CSV and its JSON):
        existing targets are first renamed aside (beside them), then every temporary file is
        renamed into place; if a rename fails (or a signal arrives) the files already moved are
        taken back and the old ones restored, and the asides are removed at the end. Then each
        folder's staged files are renamed into it.

        Raises:
            OutputError: a file declared was not written, or a rename failed (no file changed).
        """
        with critical():  # a signal takes effect once every file is in place (or restored)
            lines = self._commit_files()
            lines += [self._commit_folder(fo) for fo in self.folders]
            self._done = True
            return lines

    def _commit_files(self) -> list[str]:
        for pf in self.files:
            if not pf.tmp.exists():
                raise OutputError(pf.target, "was not written")
        mode = _umask_mode()
        aside: list[tuple[PlannedFile, Path]] = []
        placed: list[PlannedFile] = []
        try:
            for pf in self.files:
                os.chmod(pf.tmp, stat.S_IMODE(pf.path.stat().st_mode) if pf.path.exists() else mode)
                if pf.path.exists():
                    fd, old = tempfile.mkstemp(dir=pf.path.parent, prefix=f".{pf.path.stem}.kr16kin-old-",
                                               suffix=pf.path.suffix)
                    os.close(fd)
                    os.replace(pf.path, old)
                    aside.append((pf, Path(old)))
            for pf in self.files:
                os.replace(pf.tmp, pf.path)
                placed.append(pf)
        except BaseException as exc:
            for pf in placed:
                with contextlib.suppress(OSError):
                    os.replace(pf.path, pf.tmp)
            for pf, old in aside:
                with contextlib.suppress(OSError):
                    os.replace(old, pf.path)
            if isinstance(exc, OSError):
                raise OutputError(self.files[len(placed)].target if len(placed) < len(self.files) else "",
                                  f"cannot be written ({exc.strerror or exc}); nothing written") from None
            raise
        for _, old in aside:
            old.unlink(missing_ok=True)
        replaced = {id(pf) for pf, _ in aside}
        return [f"{'replaced' if id(pf) in replaced else 'wrote'} {pf.target}" for pf in self.files]

    def _commit_folder(self, fo: PlannedFolder) -> str:
        mode = _umask_mode()
        names = sorted(p.name for p in fo.staging.iterdir())
        replaced = 0
        try:
            for name in names:
                dest = fo.path / name
                if dest.resolve() in self.inputs:
                    raise OutputError(str(dest), "is also an input; refusing to overwrite it")
                if dest.is_dir() and not (fo.staging / name).is_dir():
                    raise OutputError(str(dest), "is a folder; cannot put a file there")
                replaced += dest.exists()
                os.chmod(fo.staging / name, mode)
                os.replace(fo.staging / name, dest)
            fo.staging.rmdir()
        except OSError as exc:
            raise OutputError(fo.target, f"cannot be written ({exc.strerror or exc})") from None
        return (f"wrote {len(names)} files in {fo.target}"
                + (f" ({replaced} replaced files of an earlier run)" if replaced else ""))

    def abort(self) -> None:
        """Remove every temporary file and staging folder, and the folders this plan created."""
        for pf in self.files:
            pf.tmp.unlink(missing_ok=True)
        for fo in self.folders:
            shutil.rmtree(fo.staging, ignore_errors=True)
            self._remove_created(fo.created)
        self._done = True

    @staticmethod
    def _remove_created(created: list[Path]) -> None:
        for p in reversed(created):
            try:
                p.rmdir()
            except OSError:
                break

    def __enter__(self) -> OutputPlan:
        return self

    def __exit__(self, exc_type: Any, *rest: object) -> None:
        if not self._done or exc_type is not None:
            self.abort()
