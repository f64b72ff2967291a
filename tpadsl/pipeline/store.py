"""A dataset directory of ``tpadsl run``: one run at a time, every scene complete or absent.

Layout (docs/pipeline.md)::

    DATASET/run.json          what the scenes are (IR hash, seed, stage settings); a rerun must match
    DATASET/ir.json           the compiled grammar
    DATASET/scenes/scene_NNNNNN/   complete scenes only (scene.json, sim/, render/, captions.json, record.json)
    DATASET/rejected/scene_NNNNNN.json   scenes whose every attempt failed (final, not redone)
    DATASET/skipped/scene_NNNNNN.json    scenes that could not be simulated here (redone by a rerun)
    DATASET/manifest.jsonl    one line per complete scene, in index order
    DATASET/run.log           the runs' messages
    DATASET/.tmp/             scenes being built; removed by the next run that takes the lock

A scene is built in ``.tmp/`` and renamed into ``scenes/`` when complete (``rename`` is atomic),
so a ``kill -9`` at any moment leaves every scene either complete or invisible. The lock is an
exclusive ``flock`` on ``.tpadsl.lock`` (holding the pid); the kernel drops it when its holder
dies, so a killed run's lock never blocks the next.
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import shutil
from pathlib import Path

from .. import dirlock
from ..errors import TpaError
from .config import identity_hash

LOCK = ".tpadsl.lock"
RUN_FORMAT = "tpadsl.run"


class DatasetError(TpaError):
    """A dataset directory cannot be used: in use by another run, or holding another dataset."""


def scene_name(index: int) -> str:
    return f"scene_{index:06d}"


def index_of(name: str) -> int | None:
    stem = name.split(".")[0]
    if stem.startswith("scene_") and stem[6:].isdigit():
        return int(stem[6:])
    return None


class Dataset:
    """A locked dataset directory (a context manager)."""

    def __init__(self, path):
        self.path = Path(path)
        self.scenes, self.rejected, self.skipped = (self.path / d for d in ("scenes", "rejected", "skipped"))
        self.tmp = self.path / ".tmp"
        self._fd: int | None = None

    # -- lock --------------------------------------------------------------------------------
    def __enter__(self) -> "Dataset":
        if self.path.exists() and not self.path.is_dir():
            raise DatasetError(f"dataset path {self.path} exists and is not a directory")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise DatasetError(f"cannot create dataset directory {self.path}: {e.strerror or e}") from None
        self._lock()
        try:
            shutil.rmtree(self.tmp, ignore_errors=True)       # what a killed run was building
            for d in (self.scenes, self.rejected, self.skipped, self.tmp):
                d.mkdir(exist_ok=True)
        except BaseException:
            self.release()
            raise
        return self

    def __exit__(self, *exc) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
        self.release()

    def _lock(self) -> None:
        self._fd = dirlock.acquire(self.path / LOCK, error=DatasetError,
                                   busy=f"dataset {self.path} is in use by another tpadsl run; "
                                        "two runs never share a dataset")

    def release(self) -> None:
        dirlock.release(self.path / LOCK, self._fd)
        self._fd = None

    # -- identity ----------------------------------------------------------------------------
    def claim(self, ident: dict) -> None:
        """Record what this dataset is, or refuse a run whose settings differ from the first's."""
        run = self.path / "run.json"
        want = identity_hash(ident)
        if run.exists():
            try:
                doc = json.loads(run.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                raise DatasetError(f"{run} is unreadable; this directory is not a dataset tpadsl can resume",
                                   hint="choose another directory") from None
            if doc.get("identity_hash") != want:
                diff = sorted(k for k in set(ident) | set(doc.get("identity", {}))
                              if ident.get(k) != doc.get("identity", {}).get(k))
                raise DatasetError(f"dataset {self.path} was made with other settings (differing: "
                                   f"{', '.join(diff) or '?'}); a rerun must use the same grammar, seed "
                                   "and stage settings", hint="choose another directory, or rerun with the "
                                   "settings of run.json")
            return
        if any(self.scenes.iterdir()) or any(self.rejected.iterdir()):
            raise DatasetError(f"{self.path} holds scenes but no run.json; not resuming it",
                               hint="choose another directory")
        self.write_json(run, {"format": RUN_FORMAT, "identity": ident, "identity_hash": want})

    # -- files -------------------------------------------------------------------------------
    def write_text(self, path: Path, text: str) -> None:
        """Write ``path`` atomically (its temporary lives in ``.tmp/``, which a rerun clears)."""
        tmp = self.tmp / f"{path.name}.{os.getpid()}.{secrets.token_hex(4)}"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)

    def write_json(self, path: Path, doc) -> None:
        self.write_text(path, json.dumps(doc, indent=1, ensure_ascii=False, sort_keys=False) + "\n")

    def build_dir(self, index: int) -> Path:
        d = self.tmp / f"{scene_name(index)}.{os.getpid()}.{secrets.token_hex(4)}"
        d.mkdir(parents=True)
        return d

    # -- what is there -----------------------------------------------------------------------
    def finished(self) -> set[int]:
        """Indices that are done: complete scenes and final rejections (not skipped ones)."""
        out = set()
        for d in (self.scenes, self.rejected):
            for e in os.scandir(d):
                i = index_of(e.name)
                if i is not None and (e.is_dir() or e.name.endswith(".json")):
                    out.add(i)
        return out

    def complete(self) -> list[int]:
        return sorted(i for e in os.scandir(self.scenes) if (i := index_of(e.name)) is not None)

    def records(self, which: str) -> list[dict]:
        """The records of ``scenes`` (``record.json`` of each), ``rejected`` or ``skipped``, by index."""
        base = getattr(self, which)
        out = []
        for e in sorted(os.scandir(base), key=lambda e: e.name):
            if index_of(e.name) is None:
                continue
            p = Path(e.path) / "record.json" if which == "scenes" else Path(e.path)
            try:
                out.append(json.loads(p.read_text(encoding="utf-8")))
            except (OSError, ValueError):
                continue
        return out


def publish(tmp_dir: Path, final: Path) -> None:
    """Move a complete scene into place (atomic); a scene already there is kept."""
    try:
        os.rename(tmp_dir, final)
    except OSError as e:
        if e.errno in (errno.EEXIST, errno.ENOTEMPTY):
            shutil.rmtree(tmp_dir, ignore_errors=True)
            return
        raise
