"""File helpers shared by every room: atomic (and, where asked, durable) writes, and folder locks.

- ``atomic_path``: a file appears whole or not at all, also when the process is
  killed mid-write. With ``durable=True`` the file's data and the rename reach the
  disk before the call returns (fsync of the file, then of its folder), so a power
  loss cannot leave a complete-looking file whose data never got written.
- ``FolderLock``: one process at a time works in a folder (a run's or a sweep's
  output). The lock is an OS advisory lock (``flock``) on a file in the folder; the
  kernel drops it when its process ends, however it ends, so a killed process never
  leaves a folder locked.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import secrets
import shutil
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType

from ics_lab.errors import ConfigError

LOCK_NAME = ".ics-lab.lock"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, durable: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` in one rename.

    A crash or an exception leaves the old file (or no file) in place, never half of one.
    The temporary file is created with mode 0o666 less the process umask, as a plain
    ``open()`` would make it (the umask itself is never read or changed).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp_path = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
        try:
            os.close(os.open(tmp_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:  # another write's temporary name: draw again
            continue
    try:
        yield tmp_path
        if durable:
            sync_file(tmp_path)
        os.replace(tmp_path, target)
        if durable:
            sync_folder(target.parent)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def sync_file(path: str | os.PathLike) -> None:
    """Flush a file's data to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sync_folder(path: str | os.PathLike) -> None:
    """Flush a folder's entries (a rename, a new file) to the disk."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_text_atomic(path: str | os.PathLike, text: str, durable: bool = False) -> None:
    with atomic_path(path, durable) as tmp:
        tmp.write_text(text)


def not_a_folder(path: Path, option: str) -> ConfigError | None:
    """The error for an output folder path that exists and is not a folder, if it is one."""
    if path.exists() and not path.is_dir():
        return ConfigError(f"{option} {path}: exists and is not a folder; pass a folder path")
    return None


def free_space(folder: Path) -> str:
    """"; X MB free on its file system" for an error about a write into ``folder`` that failed
    ("" where even that cannot be read)."""
    try:
        return f"; {shutil.disk_usage(folder).free / 1e6:.2f} MB free on its file system"
    except OSError:
        return ""


def cannot_write(path: Path, option: str, exc: OSError) -> ConfigError:
    """The error for an output folder that cannot be written."""
    return ConfigError(f"{option} {path}: cannot write there ({exc.strerror or exc}); pass a writable folder")


class FolderLock:
    """Hold ``folder`` for this process: a second holder is refused at once with a message
    naming the process that holds it (its pid, host, command and start time).

    Use as a context manager, or ``acquire()``/``release()``. The lock file (``.ics-lab.lock``)
    is removed on release; one left by a killed process holds no lock and is taken over.
    """

    def __init__(self, folder: str | os.PathLike, option: str = "--out") -> None:
        self.folder = Path(folder)
        self.option = option
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None
        self._nested = False

    @property
    def _key(self) -> Path:
        return self.folder.resolve()

    _held: dict[Path, int] = {}  # folders this process holds -> how many holders: taking one again is allowed

    def acquire(self) -> FolderLock:
        if self._fd is not None or self._key in FolderLock._held:
            if self._fd is None:
                FolderLock._held[self._key] += 1
                self._nested = True
            return self
        error = not_a_folder(self.folder, self.option)
        if error:
            raise error
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise cannot_write(self.folder, self.option, exc) from None
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                raise cannot_write(self.folder, self.option, exc) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_holder(fd)
                os.close(fd)
                raise ConfigError(f"{self.option} {self.folder}: in use by {holder}; wait for it to finish, stop "
                                  f"it, or pass another folder") from None
            # The file may have been removed (released) between our open and our lock: then
            # we hold a lock on a file nobody else sees; open the current one again.
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        holder = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv)[:300],
                  "since": time.strftime("%Y-%m-%d %H:%M:%S")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(holder) + "\n").encode(), 0)
        self._fd = fd
        FolderLock._held[self._key] = 1
        return self

    def release(self) -> None:
        if self._nested:
            self._nested = False
            FolderLock._held[self._key] -= 1
            return
        if self._fd is None:
            return
        FolderLock._held.pop(self._key, None)
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()  # before the unlock: a newcomer then makes a fresh file
        os.close(self._fd)  # closing drops the lock
        self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.release()


def _read_holder(fd: int) -> str:
    try:
        holder = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        return (f"process {holder['pid']} on {holder['host']} ({holder['command']}, since "
                f"{holder['since']})")
    except (ValueError, KeyError, TypeError, OSError):
        return "another ics-lab process"
