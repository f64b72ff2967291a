"""Reading JSON files with errors that name the file (and the line and column for bad JSON).

Files are read through :func:`tpadsl.files.read_text` (regular files only, size-capped) and must
hold strict JSON: ``NaN``, ``Infinity`` and numbers too large for a double (``1e400``) are refused,
so every number a tpadsl file holds is finite.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .errors import SceneFormatError
from .files import read_text
from .limits import MAX_JSON_BYTES


class _NonFinite(ValueError):
    pass


def _constant(name: str):
    raise _NonFinite(f"{name} is not a number JSON allows")


def _float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise _NonFinite(f"{text} is too large for a finite number")
    return v


def loads_strict(text: str):
    """``json.loads`` that refuses NaN, Infinity and overflowing numbers (ValueError)."""
    return json.loads(text, parse_constant=_constant, parse_float=_float)


def read_json(path, *, error=SceneFormatError, what: str = "file", limit: int = MAX_JSON_BYTES):
    """The parsed content of a JSON file; ``error`` (a TpaError class) when unreadable or invalid."""
    p = Path(path)
    text = read_text(p, limit=limit, what=what, error=error)
    try:
        return loads_strict(text)
    except json.JSONDecodeError as exc:
        raise error(f"{p}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    except _NonFinite as exc:
        raise error(f"{p}: invalid JSON: {exc}") from None
    except RecursionError:
        raise error(f"{p}: invalid JSON: nested too deeply") from None
