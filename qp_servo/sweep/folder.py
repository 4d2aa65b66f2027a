"""A sweep's output folder: made for the sweep, held by one sweep at a time.

:func:`hold_folder` creates the folder (and its missing parents) and locks it with an
exclusive ``flock`` on ``DIR/.sweep.lock``, which holds the sweep's pid. A second sweep
on the same folder, in this process or another, is refused (:class:`FolderInUse`)
instead of running beside the first and overwriting its rows. The kernel releases
the lock when its process ends, however it ends: the file a killed sweep leaves
behind does not block the next one. On release the lock file is removed, and the
folders that were made for the sweep are removed again if they are left empty (a
sweep refused or failed before its first output leaves nothing).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from .spec import InvalidSweep

#: The lock file in a sweep folder (its holder's pid as text).
LOCK_FILE = ".sweep.lock"


class FolderError(InvalidSweep):
    """The sweep folder cannot be created or written."""


class FolderInUse(FolderError):
    """Another sweep holds the folder."""


def _missing(path: Path) -> list[Path]:
    """``path`` and its ancestors that do not exist, deepest first."""
    missing = []
    for folder in (path, *path.parents):
        if folder.exists():
            break
        missing.append(folder)
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) while they are empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


def _holder(fd: int) -> str:
    """The pid the lock file's holder wrote, or ``""``."""
    with contextlib.suppress(OSError, UnicodeDecodeError):
        text = os.pread(fd, 32, 0).decode().strip()
        return text if text.isdigit() else ""
    return ""


def _lock(out: Path) -> int:
    """An open descriptor of ``out``'s lock file, exclusively locked by this process."""
    path = out / LOCK_FILE
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise FolderError(
                f"cannot write to the sweep folder {out}: {exc.strerror or exc}"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            pid = _holder(fd)
            os.close(fd)
            by = f" (pid {pid})" if pid else ""
            raise FolderInUse(
                f"{out} is in use by another sweep{by}: wait for it to end, or choose another --out"
            ) from None
        # The holder may have removed the file between the open and the lock: this
        # descriptor then locks a file no one else can see; lock the one at the path.
        try:
            here = os.stat(path)
        except FileNotFoundError:
            here = None
        mine = os.fstat(fd)
        if here is not None and (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino):
            return fd
        os.close(fd)


@contextlib.contextmanager
def hold_folder(out_dir: str | Path) -> Iterator[Path]:
    """Create ``out_dir`` if needed and hold it for one sweep until the block ends
    (module doc).

    Raises:
        FolderError: The folder cannot be created, or its lock file not written.
        FolderInUse: Another sweep (a process still running) holds it.
    """
    out = Path(out_dir)
    made = _missing(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _remove_empty(made)
        raise FolderError(f"cannot create the sweep folder {out}: {exc.strerror or exc}") from None
    try:
        fd = _lock(out)
    except FolderError:
        _remove_empty(made)
        raise
    try:
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError as exc:
            raise FolderError(
                f"cannot write to the sweep folder {out}: {exc.strerror or exc}"
            ) from None
        yield out
    finally:
        with contextlib.suppress(OSError):
            os.unlink(out / LOCK_FILE)
        os.close(fd)
        _remove_empty(made)
