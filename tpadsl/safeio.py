"""Bounded reading of regular files, with no other tpadsl import (errors.py quotes sources through
it, and :mod:`tpadsl.files` builds on it): devices, FIFOs, sockets and /proc, /sys, /dev are refused
before a byte is read, and no more than the limit is ever read."""

from __future__ import annotations

import os
import stat
from pathlib import Path

MAX_SOURCE_BYTES = 1 << 20   # a .tpa file (re-exported by tpadsl.limits, where the limits are listed)

# Pseudo file systems whose entries look like regular files (size 0) but are not documents.
_PSEUDO_ROOTS = ("/proc", "/sys", "/dev")


class ReadRefused(Exception):
    """A file that is not read: missing, not a regular file, or over its size limit."""


def is_pseudo(path: Path) -> bool:
    """Whether ``path`` (resolved) lies in /proc, /sys or /dev."""
    s = str(path)
    return any(s == r or s.startswith(r + "/") for r in _PSEUDO_ROOTS)


def read_bytes(path, *, limit: int, what: str = "file", error=ReadRefused) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; ``error`` otherwise."""
    p = Path(path)
    real = Path(os.path.realpath(p))
    if is_pseudo(real):
        raise error(f"cannot read {what} {p}: not a regular file ({real.parent} is a system directory)")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"cannot read {what} {p}: not a regular file")
        if st.st_size > limit:
            raise error(f"cannot read {what} {p}: {st.st_size} bytes, more than the limit of {limit}")
        chunks, total = [], 0
        while True:
            b = os.read(fd, min(1 << 20, limit + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
            if total > limit:
                raise error(f"cannot read {what} {p}: more than the limit of {limit} bytes")
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


