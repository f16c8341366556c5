"""Files and folders written whole or not at all, and files read with a size limit.

Every output of forage (a campaign's run files and tables, ``reproduce``'s tables and figures, a
result folder) is written through this module: into a temporary file (or folder) in the
destination's folder, flushed to disk, then renamed into place. Whenever the process is killed or
the disk fills, a reader sees the old file or the new one, never a torn or empty one; a failed
write removes its temporary file and raises :class:`~forage.errors.ResultError` naming the path.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import fcntl
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from .errors import ResultError

TEMP_SUFFIX = ".tmp"  # temporary files and folders: ``.NAME.<random>.tmp`` beside NAME
_UMASK = os.umask(0)  # read it (mkstemp makes files private; written files follow the umask)
os.umask(_UMASK)


def _cannot(action: str, path: Path, exc: OSError) -> ResultError:
    return ResultError(f"cannot {action} {path}: {exc.strerror or exc}")


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object]) -> Path:
    """Write ``path`` by calling ``write(stream)`` on a temporary file in its folder, then fsync and
    ``os.replace``: the file is either wholly written or left as it was. Returns the path.

    Raises:
        ResultError: the folder cannot be written (missing, read-only, full disk...).
    """
    path = Path(path)
    try:
        handle, temporary = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=TEMP_SUFFIX
        )
    except OSError as exc:
        raise _cannot("write to", path.parent, exc) from None
    try:
        os.fchmod(handle, 0o666 & ~_UMASK)
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except OSError as exc:
        Path(temporary).unlink(missing_ok=True)
        raise _cannot("write", path, exc) from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def write_bytes(path: str | Path, data: bytes) -> Path:
    """:func:`atomic_write` of ``data``."""
    return atomic_write(path, lambda stream: stream.write(data))


def write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write` of ``text`` as UTF-8."""
    return write_bytes(path, text.encode())


def create_once(path: str | Path, data: bytes) -> None:
    """Create ``path`` holding ``data`` unless it exists; an existing file is never replaced (it may
    be locked by another process) and no empty or partial file is ever left (the data is written
    to a temporary file first, then hard-linked into place)."""
    path = Path(path)
    if path.exists():
        return
    try:
        handle, name = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=TEMP_SUFFIX
        )
    except OSError as exc:
        raise _cannot("create", path, exc) from None
    temporary = Path(name)
    try:
        os.fchmod(handle, 0o666 & ~_UMASK)
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        try:
            os.link(temporary, path)
        except FileExistsError:  # another process made it first: use theirs
            pass
        except FileNotFoundError:  # that process, holding it, cleared our temporary file
            if not path.exists():
                raise
    except OSError as exc:
        raise _cannot("create", path, exc) from None
    finally:
        temporary.unlink(missing_ok=True)


def read_at_most(path: str | Path, limit: int) -> bytes:
    """The first ``limit + 1`` bytes of ``path`` at most (so that ``len(data) > limit`` tells a file
    that is too large), whatever it is: a regular file, a pipe, ``/dev/zero``. Raises OSError."""
    with open(path, "rb") as stream:
        return stream.read(limit + 1)


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """An exclusive lock (flock) on a folder, held by this process until the block ends."""
    handle = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        os.close(handle)


_RENAME_EXCHANGE = 2  # renameat2 flag (Linux >= 3.15): swap two paths atomically
_AT_FDCWD = -100


def _exchange(first: Path, second: Path) -> bool:
    """Swap two paths in one atomic step (Linux ``renameat2``); False where it is unavailable."""
    libc_name = ctypes.util.find_library("c")
    renameat2 = (
        getattr(ctypes.CDLL(libc_name, use_errno=True), "renameat2", None) if libc_name else None
    )
    if renameat2 is None:
        return False
    done = renameat2(
        _AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second), _RENAME_EXCHANGE
    )
    return bool(done == 0)


def check_folder(
    folder: Path, *, replace: bool, replaceable: Callable[[Path], bool], what: str = "result"
) -> bool:
    """Whether writing ``folder`` (:func:`write_folder`) replaces a folder there: False if there is
    none, or an empty one; True if it holds a ``what`` and ``replace``. Raises ResultError if it
    may not be written: it holds a ``what`` and not ``replace``, or anything else."""
    if not folder.exists():
        return False
    if not folder.is_dir():
        raise ResultError(f"{folder}: exists and is not a folder")
    if not any(folder.iterdir()):
        return False
    if not replaceable(folder):
        raise ResultError(f"{folder}: exists and is not a {what} folder; it is left alone")
    if not replace:
        raise ResultError(
            f"{folder} already holds a {what}: --force (replace=True) replaces it whole"
        )
    return True


def write_folder(
    folder: str | Path,
    fill: Callable[[Path], object],
    *,
    replace: bool,
    replaceable: Callable[[Path], bool],
    what: str = "result",
) -> Path:
    """Write a folder whole: ``fill(staging)`` writes its files into a temporary folder beside it,
    which then takes its place (an existing folder is swapped out atomically where Linux allows,
    and deleted). A folder that exists and is not empty is replaced only if ``replace`` and
    ``replaceable(folder)``; an empty folder is filled. Returns the folder.

    Raises:
        ResultError: the folder holds something (another ``what`` without ``replace``, or anything
            else), or it cannot be written.
    """
    folder = Path(folder)
    check_folder(folder, replace=replace, replaceable=replaceable, what=what)
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(
            tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.", suffix=TEMP_SUFFIX)
        )
    except OSError as exc:
        raise _cannot(f"write the {what} to", folder, exc) from None
    try:
        os.chmod(staging, 0o777 & ~_UMASK)
        fill(staging)
        for path in staging.iterdir():  # on disk before the folder is visible under its name
            if path.is_file():
                with open(path, "rb") as stream:
                    os.fsync(stream.fileno())
        with _folder_lock(folder.parent):
            in_place = check_folder(folder, replace=replace, replaceable=replaceable, what=what)
            if not in_place:
                os.replace(staging, folder)  # onto nothing, or onto an empty folder
            elif _exchange(staging, folder):
                shutil.rmtree(staging)  # it now holds the old folder
            else:  # no atomic swap here: move the old folder aside first
                old = Path(
                    tempfile.mkdtemp(
                        dir=folder.parent, prefix=f".{folder.name}.old.", suffix=TEMP_SUFFIX
                    )
                )
                os.replace(folder, old)
                os.replace(staging, folder)
                shutil.rmtree(old)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        raise _cannot(f"write the {what} to", folder, exc) from None
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return folder
