"""Where tpadsl keeps caches (Warp kernels, tetrahedral meshes, particles, models)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(sub: str | None = None) -> Path:
    """The cache root: ``$TPADSL_CACHE_DIR``, else ``$XDG_CACHE_HOME/tpadsl`` or ``~/.cache/tpadsl``.

    With ``sub``, that subdirectory (created on demand).
    """
    root = os.environ.get("TPADSL_CACHE_DIR")
    if root:
        base = Path(root)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "tpadsl"
    path = base / sub if sub else base
    path.mkdir(parents=True, exist_ok=True)
    return path
