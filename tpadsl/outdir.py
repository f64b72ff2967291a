"""Output directories of ``tpadsl sample -o DIR`` that cannot be corrupted.

* **One run at a time**: a run holds an exclusive ``flock`` on ``DIR/.tpadsl.lock`` (which records
  its pid); a second run is refused naming that pid. The kernel drops the lock when its holder
  dies, so a lock left by a ``kill -9`` is stale by construction and the next run takes it.
* **One dataset per directory**: the manifest (or, without one, a scene file) says which seed and
  IR the directory's scenes come from; a run with another seed or grammar is refused unless
  ``--overwrite``, which first deletes the earlier run's files (only files tpadsl writes).
* **A manifest that says what is there**: written atomically at the start (``status:
  incomplete``) and again, last, when the run ends (``complete`` or ``interrupted``), with the
  index ranges whose scenes are all present.
* **Resume**: scene files are written atomically, so a scene file that exists is complete; a rerun
  of the same command skips it.
* **No litter**: temporaries of killed runs are removed when the next run takes the lock.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from . import dirlock
from .errors import TpaError
from .files import clean_temporaries, read_text, write_atomic
from .limits import MAX_JSON_BYTES

LOCK_NAME = ".tpadsl.lock"
MANIFEST_NAME = "manifest.json"
MANIFEST_FORMAT = "tpadsl.samples"
_OURS = re.compile(r"^scene_\d{6,}(\.captions)?\.json$")


class OutputDirError(TpaError):
    """An output directory cannot be used: in use, holding another dataset, or not writable."""


def _os_error(path, exc: OSError, what: str) -> OutputDirError:
    return OutputDirError(f"cannot {what} {path}: {exc.strerror or exc}")


def _merge(ranges: list, new: tuple) -> list:
    out = []
    for a, b in sorted([tuple(r) for r in ranges] + [new]):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


class OutputDir:
    """A locked output directory for the scenes of one (seed, IR) dataset; a context manager."""

    def __init__(self, path, *, seed: int, ir_hash: str, source=None, overwrite: bool = False):
        self.path = Path(path)
        self.seed, self.ir_hash, self.source, self.overwrite = seed, ir_hash, source, overwrite
        self.lock_fd: int | None = None
        self.previous: dict | None = None

    # -- lifecycle -------------------------------------------------------------------------------
    def __enter__(self) -> OutputDir:
        self._make()
        self._lock()
        try:
            clean_temporaries(self.path, only_dead=False)   # we hold the lock: nobody else writes here
            self._check_identity()
        except BaseException:
            self.release()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def _make(self) -> None:
        p = self.path
        if p.exists() and not p.is_dir():
            raise OutputDirError(f"output path {p} exists and is not a directory")
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _os_error(p, exc, "create output directory") from None
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputDirError(f"output directory {p} is not writable")

    def _lock(self) -> None:
        self.lock_fd = dirlock.acquire(self.path / LOCK_NAME, error=OutputDirError,
                                       busy=f"output directory {self.path} is in use by another tpadsl run")

    def release(self) -> None:
        """Drop the lock (removing the lock file first, so that a waiting run re-checks it)."""
        dirlock.release(self.path / LOCK_NAME, self.lock_fd)
        self.lock_fd = None

    # -- what is there ---------------------------------------------------------------------------
    def _read_manifest(self) -> dict | None:
        m = self.path / MANIFEST_NAME
        if not m.exists():
            return None
        try:
            from .jsonfile import loads_strict
            doc = loads_strict(read_text(m, limit=MAX_JSON_BYTES, what="manifest"))
        except (TpaError, ValueError):
            return {}
        return doc if isinstance(doc, dict) and doc.get("format") == MANIFEST_FORMAT else {}

    def _some_scene_identity(self):
        """(seed, IR hash) of one scene file in the directory, {} when unreadable, None when none."""
        with os.scandir(self.path) as it:
            for e in it:
                if _OURS.match(e.name) and ".captions." not in e.name:
                    try:
                        from .jsonfile import loads_strict
                        doc = loads_strict(read_text(e.path, limit=MAX_JSON_BYTES, what="scene file"))
                        return doc.get("seed"), doc.get("ir", {}).get("hash")
                    except (TpaError, ValueError, AttributeError):
                        return {}
        return None

    def _check_identity(self) -> None:
        man = self._read_manifest()
        if man:
            found = (man.get("seed"), man.get("ir_hash"))
        else:
            found = self._some_scene_identity()
            if found is None and man is None:
                return                      # an empty (or foreign-files-only) directory
        if found == (self.seed, self.ir_hash) and not self.overwrite:
            self.previous = man or None
            return
        if not self.overwrite:
            what = ("scenes of seed {}, IR {}...".format(found[0], str(found[1])[:19]) if found
                    else "scene files or a manifest tpadsl cannot read")
            raise OutputDirError(f"output directory {self.path} holds {what}; this run is seed {self.seed}, "
                                 f"IR {self.ir_hash[:19]}...",
                                 hint="choose another directory, rerun with the same seed and grammar to "
                                      "resume, or pass --overwrite to replace them")
        self.clear()

    def clear(self) -> None:
        """Delete the files an earlier run wrote (scene files, captions, IR, manifest); nothing else."""
        with os.scandir(self.path) as it:
            names = [e.name for e in it if _OURS.match(e.name) or e.name in (MANIFEST_NAME, "ir.json")]
        for name in names:
            try:
                os.unlink(self.path / name)
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise _os_error(self.path / name, exc, "remove") from None

    # -- the manifest ----------------------------------------------------------------------------
    def complete_ranges(self) -> list:
        prev = self.previous or {}
        return [list(r) for r in prev.get("complete_ranges", []) if isinstance(r, list) and len(r) == 2]

    def write_manifest(self, report: dict, *, status: str, span: tuple | None = None) -> None:
        """Write the manifest atomically: ``report`` plus status and the complete index ranges
        (``span`` = [start, stop) is added when every scene in it is present)."""
        ranges = self.complete_ranges()
        if span is not None and span[1] > span[0]:
            ranges = _merge(ranges, span)
        doc = {"format": MANIFEST_FORMAT, "status": status, **report, "complete_ranges": ranges}
        write_atomic(self.path / MANIFEST_NAME, json.dumps(doc, indent=1) + "\n")
