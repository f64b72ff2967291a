"""One run per directory: an exclusive ``flock`` on a lock file that records who holds it.

Used by sampling into an output directory (:mod:`tpadsl.outdir`) and by the dataset pipeline
(:mod:`tpadsl.pipeline.store`). The kernel drops the lock when its holder dies (even by kill -9),
so a stale lock never blocks a later run; the file's pid, host and time only say who held it.
"""

from __future__ import annotations

import errno
import fcntl
import os
import socket
import time
from pathlib import Path


def acquire(lock: Path, *, error, busy: str) -> int:
    """The descriptor of ``lock``, exclusively locked by this process with our pid written in it.

    ``error(message[, hint=...])`` is raised when the file cannot be made or locked; when another
    process holds it, the message is ``busy`` followed by that process's pid."""
    for _ in range(20):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise error(f"cannot create lock file {lock}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = os.read(fd, 4096).decode("utf-8", "replace").split()
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise error(f"cannot lock {lock}: {exc.strerror or exc}") from None
            raise error(f"{busy} (pid {holder[0] if holder else '?'}, lock {lock})",
                        hint="wait for it to finish, or choose another directory") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if not same:        # the holder removed the file while we waited: lock the new one
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        os.write(fd, f"{os.getpid()} {socket.gethostname()} {stamp}\n".encode())
        return fd
    raise error(f"cannot lock {lock}: it keeps changing")


def release(lock: Path, fd: int | None) -> None:
    """Drop the lock (removing the file first, so that a waiting run re-checks it)."""
    if fd is None:
        return
    try:
        os.unlink(lock)
    except OSError:
        pass
    os.close(fd)
