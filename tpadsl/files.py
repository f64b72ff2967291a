"""Reading and writing files safely: regular files only, bounded reads, atomic writes that honour
the umask, and temporaries that a killed process leaves behind recognised and removed.

Every file tpadsl reads on a user's behalf (grammars, imports, IR and scene files) goes through
:func:`read_text`: it opens without blocking (a FIFO never hangs), refuses anything that is not a
regular file (devices, FIFOs, sockets, directories, ``/proc`` entries) and reads at most
``limit`` bytes, so that ``/dev/zero`` cannot exhaust memory. Errors name the file and the reason,
never its content; invalid UTF-8 is reported with ``file:line:col``.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import shutil
from pathlib import Path

from .errors import TpaError
from .safeio import is_pseudo, read_bytes as _read_bytes  # noqa: F401 (is_pseudo is used by callers)

class FileReadError(TpaError):
    """A file cannot be read: missing, not a regular file, too large, or not UTF-8 text."""


def read_bytes(path, *, limit: int, what: str = "file", error=FileReadError) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; ``error`` otherwise."""
    return _read_bytes(path, limit=limit, what=what, error=error)


def read_text(path, *, limit: int, what: str = "file", error=FileReadError) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes (see :func:`read_bytes`)."""
    data = read_bytes(path, limit=limit, what=what, error=error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = utf8_position(data, exc.start)
        raise error(f"{path}:{line}:{col}: invalid UTF-8 (byte 0x{data[exc.start]:02x}); "
                    f"{what}s are UTF-8 text") from None


def utf8_position(data: bytes, offset: int) -> tuple[int, int]:
    """1-based line and column (in characters) of byte ``offset``."""
    line_start = data.rfind(b"\n", 0, offset) + 1
    line = data.count(b"\n", 0, offset) + 1
    col = len(data[line_start:offset].decode("utf-8", errors="replace")) + 1
    return line, col


# ---- writing ------------------------------------------------------------------------------------
_TMP_RE = re.compile(r"^\..+\.(\d+)\.[0-9a-f]{8}\.tmp$")


def _umask() -> int:
    mask = os.umask(0o022)   # the only portable way to read it; set straight back
    os.umask(mask)
    return mask


def umask_mode(mode: int = 0o666) -> int:
    """``mode`` less the process's umask: the permissions a newly created file gets."""
    return mode & ~_umask()


def temporary_name(path: Path) -> Path:
    """A hidden sibling of ``path`` that names the writing process (``.NAME.PID.RAND.tmp``)."""
    return path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"


def write_atomic(path, data: str | bytes, *, mode: int = 0o666) -> None:
    """Write a file so that readers never see half of it; its mode is ``mode`` less the umask."""
    path = Path(path)
    tmp = temporary_name(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)   # the kernel applies the umask
    try:
        try:
            view = memoryview(raw)
            while view:
                n = os.write(fd, view)
                view = view[n:]
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def pid_alive(pid: int) -> bool:
    """Whether a process with this id exists (on this host)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_temporaries(directory, *, only_dead: bool = True, patterns=(_TMP_RE,)) -> list[Path]:
    """Remove the temporaries of :func:`write_atomic` (and any other ``patterns`` whose first group is
    a pid) left in ``directory`` by processes that no longer run (all of them if not ``only_dead``)."""
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for e in entries:
        for pat in patterns:
            m = pat.match(e.name)
            if m and (not only_dead or not pid_alive(int(m.group(1)))):
                try:
                    if e.is_dir(follow_symlinks=False):
                        shutil.rmtree(e.path, ignore_errors=True)
                    else:
                        os.unlink(e.path)
                    removed.append(Path(e.path))
                except OSError:
                    pass
                break
    return removed


ENV_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO,
                        errno.ENOTDIR, errno.EISDIR, errno.EEXIST, errno.ENOENT, errno.EMFILE})
"""``errno`` values that mean the environment (disk, permissions, paths), not the program, failed."""
