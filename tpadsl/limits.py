"""The documented limits of tpadsl (see docs/language.md, "Limits").

Everything a user or a file can make large is capped here, so that no input can make tpadsl read,
allocate or run without bound. Values beyond a limit are refused with a clear error, never
clamped silently. Lengths in metres, times in seconds.
"""

from __future__ import annotations

import math
import os

from .errors import TpaError

# ---- files ---------------------------------------------------------------------------------------
from .safeio import MAX_SOURCE_BYTES  # noqa: E402,F401  (a .tpa file: 1 MiB)
"""Largest .tpa file read (1 MiB; the default grammar is 17 KiB; parsing takes about 9 ms per KiB)."""
MAX_JSON_BYTES = 64 << 20
"""Largest IR, scene or captions JSON file read (64 MiB)."""
MAX_IMPORT_DEPTH = 32
"""Deepest chain of imports (a imports b imports c ...)."""
MAX_IMPORTED_FILES = 1000
"""Most distinct files one program may load."""
MAX_TOKEN_QUOTE = 60
"""Characters of a bad token quoted in a syntax error."""

# ---- sampling ------------------------------------------------------------------------------------
MAX_ATTEMPTS = 100_000
"""Largest attempt budget per scene (``--max-attempts``)."""
MAX_INDEX = 2**63 - 1
"""Largest scene index (and seed)."""
MAX_SCENE_OBJECTS = 10_000
"""Most objects (nodes of the parse tree) in one scene."""
MAX_RECORDED_FAILURES = 10_000
"""Failures listed one by one in a manifest (the count is always exact)."""


def max_workers() -> int:
    """Most worker processes accepted: four per core (``--workers``; the default is 1)."""
    return 4 * (os.cpu_count() or 1)


# ---- scene values ----------------------------------------------------------------------------------
MAX_ABS_VALUE = 1e15
"""Largest magnitude of any number in a scene file (Young's moduli of steel are ~2e11 Pa)."""
MAX_COORDINATE = 1e4
"""Largest |coordinate| of a position or domain corner [m]."""
MAX_SIZE = 1e3
"""Largest object size (each component) [m]; sizes are positive."""
MAX_SPEED = 1e4
"""Largest |velocity| component [m/s]."""
MAX_TOTAL_FRAMES = 10_000
"""Most simulated frames in a scene (``Temporal.total_frames``)."""
MAX_FPS = 1000.0
"""Highest frame rate [1/s]."""
MAX_DURATION = 3600.0
"""Longest simulated time (``simulate --duration``) [s]."""

# ---- rendering -------------------------------------------------------------------------------------
MAX_RESOLUTION = 8192
"""Largest square image size [px] (``render --resolution``)."""
MAX_VIEWS = 64
"""Most camera views (``render --views``)."""
MAX_SAMPLES = 65_536
"""Most samples per pixel (``render --samples``)."""


class LimitError(TpaError):
    """A value is outside the range tpadsl accepts."""


def check_int(name: str, value, lo: int, hi: int) -> int:
    """``value`` if it is an integer in [lo, hi], else :class:`LimitError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise LimitError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return value


def check_real(name: str, value, lo: float, hi: float, *, open_lo: bool = False) -> float:
    """``value`` if it is a finite number in [lo, hi] ((lo, hi] when ``open_lo``), else LimitError."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (value > lo if open_lo else value >= lo) and value <= hi
    if not ok:
        raise LimitError(f"{name} must be a finite number in {'(' if open_lo else '['}{lo:g}, {hi:g}], "
                         f"got {value!r}")
    return float(value)
