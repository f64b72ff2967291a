"""Reading JSON files with errors that name the file (and the line and column for bad JSON)."""

from __future__ import annotations

import json
from pathlib import Path

from .errors import SceneFormatError


def read_json(path, *, error=SceneFormatError, what: str = "file"):
    """The parsed content of a JSON file; ``error`` (a TpaError class) when unreadable or invalid."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise error(f"cannot read {what} {p}: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{p}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
