"""The lock that keeps a second sweep out of a folder while any process of the first lives.

``skyground trials`` locks ``DIR/.shard-K-of-N.lock`` (an advisory ``flock``) before it
changes anything in the sweep folder, and hands the locked descriptor to every trial it
starts: a descriptor inherited across ``fork`` and ``exec`` shares the lock, and the kernel
drops it only when the last process holding it ends, however it ends. So while the sweep
or any of its trials is alive (an orphan too, if one escaped its parent-death signal),
another ``skyground trials`` of the same shard into that folder is refused before it
touches anything. Each shard has its own lock, so the shards of a job array may share a
folder. The file stays behind, empty: removing a lock file races with a process that has
just opened it, and the aggregate and ``trials merge`` read only the ``seed-*`` folders.
"""

from __future__ import annotations

import fcntl
import logging
import os
from pathlib import Path

log = logging.getLogger(__name__)


def lock_name(shard: tuple[int, int]) -> str:
    """The lock file's name for shard ``(K, N)``."""
    return f".shard-{shard[0]}-of-{shard[1]}.lock"


def _try_lock(fd: int, path: Path) -> bool:
    """Lock ``fd`` at once; False if another process holds the lock."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as exc:  # a file system without locks (some NFS or Lustre mounts)
        log.warning("cannot lock %s (%s): a second sweep into this folder will not be refused", path, exc)
    return True


def processes_with_open(path: Path) -> list[int]:
    """The live processes that have ``path`` open (Linux ``/proc``; empty where not visible)."""
    target = str(path.resolve())
    pids = []
    for fd_dir in Path("/proc").glob("[0-9]*/fd"):
        try:
            if any(os.readlink(link) == target for link in fd_dir.iterdir()):
                pids.append(int(fd_dir.parent.name))
        except OSError:  # ended meanwhile, or another user's
            continue
    return sorted(pids)


class SweepLock:
    """The lock of one shard of a sweep in folder ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        The sweep folder.
    shard : tuple of int
        ``(K, N)`` of ``--shard K/N``.
    """

    def __init__(self, out_dir: Path, shard: tuple[int, int]) -> None:
        self.path = out_dir / lock_name(shard)
        self.fd: int | None = None

    def holders(self) -> list[int] | None:
        """None if no process holds the lock, else the processes holding it (see :meth:`acquire`).

        Creates nothing: a folder without the lock file has no sweep of this shard running.
        """
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_CLOEXEC)
        except FileNotFoundError:
            return None
        try:
            if _try_lock(fd, self.path):
                return None
        finally:
            os.close(fd)  # and with it the lock, if this probe took it
        return processes_with_open(self.path)

    def acquire(self) -> list[int] | None:
        """Take the lock for this process and the trials it hands :attr:`fd` to.

        Returns
        -------
        list of int or None
            None once the lock is taken; if another process holds it, the process ids that
            have the lock file open (empty when none is visible from here, e.g. on another
            host of a shared file system).
        """
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        if not _try_lock(fd, self.path):
            os.close(fd)
            return processes_with_open(self.path)
        self.fd = fd
        return None

    def release(self) -> None:
        """Close this process's descriptor (the lock lasts while a trial still holds its copy)."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
