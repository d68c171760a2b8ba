"""One owner per run folder: a lock, no silent mixing with an earlier run, write errors named.

A run claims its ``out_dir`` before it writes anything (:func:`claim_run_folder`):

- the folder is created; one that cannot be (a regular file on the path, no permission)
  stops with a :class:`~dlc.errors.DataError` naming it;
- ``run.lock`` (``pid host``) is taken with an exclusive ``flock``: a second process on the same
  folder stops with one line naming the owner. A lock left by a process that no longer runs on
  this host (kill -9, a crash) is stale: it is replaced with a warning;
- a folder that holds anything besides the lock and the ``keep`` names (Hydra's ``.hydra/``
  and job log, written before the job starts) is refused, unless ``overwrite`` is set: then the
  files an earlier run wrote (:data:`RUN_FILES`) are removed first; other files stay.

:func:`write_error` turns an ``OSError`` met while writing a run file into the
:class:`~dlc.errors.DataError` that names it (disk full, no permission).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import socket
import warnings
from collections.abc import Collection
from pathlib import Path

from dlc.errors import DataError

LOCK_NAME = "run.lock"
#: what a run writes into its folder (``overwrite=true`` removes these and their ``.tmp``)
RUN_FILES = (
    "poses_kitti.txt",
    "poses_tum.txt",
    "keyframes.txt",
    "timing.csv",
    "loops.csv",
    "keyframe_timing.csv",
    "map.ply",
    "metrics.json",
    "trajectory.png",
    "error_vs_distance.png",
)
#: folders a run writes (``save_keyframe_points``), removed whole by ``overwrite=true``
RUN_DIRS = ("keyframes",)
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_DENIED = (errno.EACCES, errno.EPERM, errno.EROFS)


def write_error(path: str | Path, err: OSError) -> DataError:
    """The :class:`DataError` for an ``OSError`` met writing ``path``, with the fix."""
    reason = err.strerror or str(err)
    if err.errno in _FULL:
        fix = "free disk space or choose an out_dir on another disk"
    elif err.errno in _DENIED:
        fix = "make the folder writable or choose another out_dir"
    else:
        fix = "check the disk, or choose another out_dir"
    return DataError(path, f"cannot write ({reason}); {fix}")


class RunFolder:
    """A claimed run folder; :meth:`release` (or leaving the ``with`` block) drops the lock."""

    def __init__(self, path: Path, lock_fd: int):
        self.path = path
        self._lock_fd: int | None = lock_fd

    def release(self) -> None:
        """Remove the lock file and unlock (idempotent)."""
        if self._lock_fd is None:
            return
        with contextlib.suppress(OSError):
            (self.path / LOCK_NAME).unlink()
        os.close(self._lock_fd)  # closing drops the flock
        self._lock_fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def claim_run_folder(
    out_dir: str | Path, *, overwrite: bool = False, keep: Collection[str] = ()
) -> RunFolder:
    """Create and lock ``out_dir`` for one run (see the module docstring).

    Args:
        out_dir: the run folder.
        overwrite: remove an earlier run's files instead of refusing the folder.
        keep: entry names that do not make the folder "not empty" and stay (Hydra's).
    """
    path = Path(out_dir)
    if path.exists() and not path.is_dir():
        raise DataError(path, "is a file, not a folder; choose another out_dir")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        problem = f"cannot create the run folder ({err.strerror or err}); choose another out_dir"
        raise DataError(path, problem) from None
    folder = RunFolder(path, _lock(path))
    try:
        _clear(path, overwrite, {LOCK_NAME, *keep})
    except BaseException:
        folder.release()
        raise
    return folder


def _lock(path: Path) -> int:
    """Take ``path/run.lock``; returns its descriptor (the ``flock`` lives as long as it)."""
    lock = path / LOCK_NAME
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise write_error(lock, err) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            locked = True
        except BlockingIOError:
            locked = False
        if not locked or _same_file(fd, lock):
            break
        os.close(fd)  # the owner released (and removed) it between open and flock: again
    owner = os.pread(fd, 256, 0).decode(errors="replace").split()
    if not locked or _alive_elsewhere(owner):
        os.close(fd)
        who = f"pid {owner[0]} on {owner[1]}" if len(owner) >= 2 else "another process"
        problem = (f"another run ({who}) is writing into this folder; wait for it to end or "
                   f"choose another out_dir (if none runs, delete {lock})")  # fmt: skip
        raise DataError(path, problem)
    if owner:
        stale = f"pid {owner[0]} on {owner[1]}" if len(owner) >= 2 else "an unknown process"
        warnings.warn(f"{lock}: replacing the stale lock of {stale} (it no longer runs)",
                      stacklevel=3)  # fmt: skip
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()} {socket.gethostname()}\n".encode(), 0)
    return fd


def _same_file(fd: int, path: Path) -> bool:
    try:
        return os.fstat(fd).st_ino == os.stat(path).st_ino
    except FileNotFoundError:
        return False


def _alive_elsewhere(owner: list[str]) -> bool:
    """Whether the lock's recorded owner may still run: another live process on this host,
    or any process on another host (which cannot be checked from here)."""
    if len(owner) < 2 or not owner[0].isdigit():
        return False
    pid, host = int(owner[0]), owner[1]
    if host != socket.gethostname():
        return True
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def check_run_folder(out_dir: str | Path, *, overwrite: bool = False) -> None:
    """Refuse, before anything is written into it (Hydra writes ``.hydra/`` and its job log
    before the job starts), an ``out_dir`` that holds an earlier run's files, unless
    ``overwrite``: so a refused rerun leaves the earlier run's folder as it was, its
    ``.hydra/config.yaml`` included. The run itself claims the folder later."""
    path = Path(out_dir)
    if overwrite or not path.is_dir():
        return
    if any((path / name).exists() for name in (*RUN_FILES, *RUN_DIRS)):
        hydra = {p.name for p in path.iterdir() if p.name.startswith(".") or p.suffix == ".log"}
        _clear(path, False, {LOCK_NAME, *hydra})


def _clear(path: Path, overwrite: bool, keep: Collection[str]) -> None:
    """Refuse a folder holding more than ``keep``; with ``overwrite``, remove the run files."""
    others = sorted(p.name for p in path.iterdir() if p.name not in keep)
    if not others:
        return
    if not overwrite:
        shown = ", ".join(others[:4]) + (", ..." if len(others) > 4 else "")
        problem = (f"is not empty ({shown}); pass overwrite=true to replace the earlier run's "
                   "files, or choose another out_dir (SLAM runs cannot be resumed)")  # fmt: skip
        raise DataError(path, problem)
    if (path / RUN_DIRS[0]).is_dir():
        shutil.rmtree(path / RUN_DIRS[0], ignore_errors=True)
    for name in RUN_FILES:
        for victim in (path / name, path / f"{name}.tmp"):
            try:
                victim.unlink(missing_ok=True)
            except OSError as err:
                problem = f"cannot remove the earlier run's file ({err.strerror or err})"
                raise DataError(victim, problem) from None
