"""A content-addressed cache of prepared artefacts (tet meshes, particles, SDF grids, surfaces).

Each artefact is one ``.npz`` file named by the sha256 of its *key*: the artefact kind, the
input mesh's content hash, the preparation parameters and the versions of the tools that made
it (tpadsl, fTetWild wrapper, Warp, trimesh). A file is written to a temporary name in the same
directory and renamed into place (``os.replace`` is atomic on POSIX), so a reader sees either
nothing or a whole artefact, and a failed preparation leaves nothing behind. Workers preparing
the same artefact at once take a per-key ``flock`` so the work is done once.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

_META = "__meta__"


def tool_versions() -> dict[str, str]:
    """Versions of everything that shapes an artefact's content (part of every key)."""
    from importlib import metadata

    from ..version import __version__
    from . import shapes
    out = {"tpadsl": __version__, "tpadsl.assets": "1", "generator": str(shapes.GENERATOR_VERSION)}
    for dist in ("pytetwild", "warp-lang", "trimesh", "fast-simplification"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "none"
    return out


def artefact_key(kind: str, *, mesh_hash: str, params: dict) -> str:
    """The cache key (hex sha256) of artefact ``kind`` of a mesh with ``params``."""
    doc = {"kind": kind, "mesh": mesh_hash, "params": params, "tools": tool_versions()}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=_jsonable)
    return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


@dataclass
class CacheStats:
    hits: int = 0
    misses: int = 0
    writes: int = 0


class ArtifactCache:
    """Artefacts under ``root/<kind>/<key[:2]>/<key>.npz`` (default root: ``cache_dir('assets')``)."""

    def __init__(self, root=None):
        if root is None:
            from ..paths import cache_dir
            root = cache_dir("assets")
        self.root = Path(root)
        self.stats = CacheStats()

    def path(self, kind: str, key: str) -> Path:
        return self.root / kind / key[:2] / f"{key}.npz"

    def get(self, kind: str, key: str) -> tuple[dict[str, np.ndarray], dict] | None:
        """``(arrays, meta)`` of a cached artefact, or None (a missing or unreadable file)."""
        p = self.path(kind, key)
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files if k != _META}
                meta = json.loads(str(z[_META]))
        except FileNotFoundError:
            return None
        except Exception:  # noqa: BLE001 - a truncated/corrupt file (zlib, zip, json errors) is a miss
            return None
        return arrays, meta

    def put(self, kind: str, key: str, arrays: dict[str, np.ndarray], meta: dict) -> Path:
        """Write an artefact atomically (temporary file + fsync + rename)."""
        p = self.path(kind, key)
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key[:16]}.", suffix=".tmp", dir=p.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, **arrays, **{_META: np.array(json.dumps(meta, default=_jsonable))})
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, p)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
        self.stats.writes += 1
        return p

    @contextmanager
    def _lock(self, kind: str, key: str):
        d = self.root / ".locks"
        d.mkdir(parents=True, exist_ok=True)
        with open(d / f"{kind}-{key[:32]}.lock", "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def get_or_compute(self, kind: str, key: str, compute: Callable[[], tuple[dict, dict]]):
        """The cached ``(arrays, meta)``, computing and storing them on a miss. An exception
        in ``compute`` propagates and nothing is written."""
        hit = self.get(kind, key)
        if hit is not None:
            self.stats.hits += 1
            return hit
        with self._lock(kind, key):
            hit = self.get(kind, key)  # another worker may have finished it meanwhile
            if hit is not None:
                self.stats.hits += 1
                return hit
            self.stats.misses += 1
            arrays, meta = compute()
            self.put(kind, key, arrays, meta)
            return arrays, meta

    def entries(self) -> list[dict]:
        """One dict per cached artefact: kind, key, bytes, and its recorded metadata."""
        out = []
        if not self.root.is_dir():
            return out
        for kind_dir in sorted(p for p in self.root.iterdir() if p.is_dir() and not p.name.startswith(".")):
            for f in sorted(kind_dir.glob("*/*.npz")):
                got = self.get(kind_dir.name, f.stem)
                meta = got[1] if got else {"error": "unreadable"}
                out.append({"kind": kind_dir.name, "key": f.stem, "bytes": f.stat().st_size, **meta})
        return out
