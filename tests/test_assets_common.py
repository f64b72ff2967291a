"""Shared helpers of the asset tests: one artefact cache per test run, the shared meshes."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import pytest

MESHES = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "meshes"
THINGI_META = MESHES.parent / "thingi10k-metadata"
WATERTIGHT = ["cow.obj", "spot.obj", "homer.obj"]        # tetrahedralised in the tests (small, closed)
OPEN = ["beetle.obj", "suzanne.obj"]                     # not watertight: robustness
_CACHE_ROOT: list[Path] = []


def cache_root() -> Path:
    """One artefact cache directory for the whole test run (removed at exit)."""
    if not _CACHE_ROOT:
        d = Path(tempfile.mkdtemp(prefix="tpadsl-assets-test-"))
        atexit.register(shutil.rmtree, d, True)
        _CACHE_ROOT.append(d)
    return _CACHE_ROOT[0]


def shared_cache():
    from tpadsl.assets import ArtifactCache
    return ArtifactCache(cache_root())


def shared_library():
    from tpadsl.assets import Library
    return Library(roots=[MESHES])


def need_meshes():
    if not MESHES.is_dir():
        pytest.skip(f"shared meshes not found at {MESHES}")


def obj(shape, size=0.3, position=(0.0, 0.5, 0.0), **extra) -> dict:
    return {"id": "o", "shape": shape, "size": [size] * 3, "position": list(position), **extra}


def file_shape(name: str) -> str:
    return f"file:{MESHES / name}"


def test_shared_meshes_present():
    need_meshes()
    assert all((MESHES / n).is_file() for n in WATERTIGHT + OPEN)
