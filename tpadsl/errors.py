"""The project's error hierarchy and compiler-style rendering.

``TpaError`` -> ``TpaSyntaxError``, ``TpaNameError``, ``TpaTypeError``, ``TpaCycleError``,
``TpaUnsatisfiableError``, ``TpaImportError``, ``SampleError``, ``SceneFormatError`` (and the
backend errors in :mod:`tpadsl.backends`). Every error may carry a :class:`~tpadsl.span.Span`.
Semantic errors are collected into one :class:`TpaErrorGroup` and reported together.
"""

from __future__ import annotations

import difflib
from typing import Iterable

from .span import Span


class TpaError(Exception):
    """Base of every error tpadsl raises on bad input."""

    kind = "error"

    def __init__(self, message: str, span: Span | None = None, *, hint: str | None = None):
        super().__init__(message)
        self.message = message
        self.span = span
        self.hint = hint
        self.sources: dict[str, str] = {}  # file -> text it was compiled from, to quote in render()

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span else ""
        tail = f" ({self.hint})" if self.hint else ""
        return f"{where}error: {self.message}{tail}"

    def render(self, sources: dict[str, str] | None = None) -> str:
        """``file:line:col: error: message``, then the source line and a caret."""
        lines = [str(self)]
        span = self.span
        text = None
        if span:
            text = (sources or {}).get(span.file, self.sources.get(span.file))
        if span and text is None and span.file and span.file.endswith(".tpa"):
            text = _read_source(span.file)   # only .tpa sources are ever quoted
        if span and text is not None and span.line >= 1:
            src_lines = text.splitlines()
            if span.line <= len(src_lines):
                src, col = _excerpt(src_lines[span.line - 1], span.col)
                lines.append(f"    {src}")
                width = 1
                if span.end_line == span.line and span.end_col > span.col:
                    width = span.end_col - span.col
                width = max(1, min(width, len(src) - col + 1))
                lines.append("    " + " " * (col - 1) + "^" + "~" * (width - 1))
        return "\n".join(lines)


QUOTE_WIDTH = 1000
"""Characters of a source line quoted around an error's column (a 50 MB line is not echoed)."""


def _excerpt(line: str, col: int) -> tuple[str, int]:
    """At most QUOTE_WIDTH characters of ``line`` around column ``col`` (1-based), and the column in it."""
    if len(line) <= QUOTE_WIDTH:
        return line, col
    start = max(0, min(col - 1 - QUOTE_WIDTH // 2, len(line) - QUOTE_WIDTH))
    piece = line[start:start + QUOTE_WIDTH]
    return ("..." if start else "") + piece + ("..." if start + QUOTE_WIDTH < len(line) else ""), \
        col - start + (3 if start else 0)


_SOURCE_READER = None
"""How render() reads a .tpa file it was not given (set by :mod:`tpadsl.files`: regular files
only, size-capped); None reads nothing."""


def set_source_reader(reader) -> None:
    global _SOURCE_READER
    _SOURCE_READER = reader


def _read_source(path: str) -> str | None:
    if _SOURCE_READER is None:
        return None
    try:
        return _SOURCE_READER(path)
    except TpaError:
        return None


class TpaSyntaxError(TpaError):
    """The text is not a .tpa program."""


class TpaNameError(TpaError):
    """A name is unknown, duplicated or ambiguous."""


class TpaTypeError(TpaError):
    """An expression, distribution or constraint has the wrong type or arity."""


class TpaCycleError(TpaError):
    """Definitions depend on each other in a cycle."""


class TpaUnsatisfiableError(TpaError):
    """A production, dynamic model or constraint can never be satisfied."""


class TpaImportError(TpaError):
    """An imported file cannot be found or read."""


class SampleError(TpaError):
    """Sampling a scene failed (exhausted attempts, violated criteria operands)."""


class SceneFormatError(TpaError):
    """A scene or IR file is malformed or does not match its schema."""


# ---- backends (re-exported by tpadsl.backends) ----


class BackendError(TpaError):
    """A backend cannot be found, loaded or run."""


class BackendNotFoundError(BackendError):
    """No installed backend has the requested name or family."""


class BackendUnavailableError(BackendError):
    """A backend is installed but cannot run here (missing dependency or device)."""


class SimulationFailed(BackendError):
    """A simulation ran but failed (divergence, inverted elements, time-out).

    ``reason`` is a short machine-friendly cause, e.g. ``"diverged"``; ``frame`` is the output
    frame at which it was detected, when known.
    """

    def __init__(self, reason: str, *, detail: str = "", frame: int | None = None,
                 backend: str | None = None):
        at = f" at frame {frame}" if frame is not None else ""
        by = f"{backend}: " if backend else ""
        more = f" ({detail})" if detail else ""
        super().__init__(f"{by}simulation failed{at}: {reason}{more}")
        self.reason = reason
        self.detail = detail
        self.frame = frame
        self.backend = backend


class TpaErrorGroup(TpaError):
    """Several errors, reported together in source order."""

    def __init__(self, errors: Iterable[TpaError]):
        errs = sorted(errors, key=_order)
        self.errors = errs
        first = errs[0]
        super().__init__(first.message, first.span)

    def __str__(self) -> str:
        return "\n".join(str(e) for e in self.errors)

    def render(self, sources: dict[str, str] | None = None) -> str:
        body = "\n".join(e.render({**self.sources, **(sources or {})}) for e in self.errors)
        n = len(self.errors)
        return f"{body}\n{n} error{'s' if n != 1 else ''} found"


def _order(e: TpaError):
    s = e.span
    return (s.file, s.line, s.col) if s else ("", 0, 0)


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """A "did you mean 'x'?" hint from the closest candidates, or None."""
    best = difflib.get_close_matches(name, sorted(set(candidates)), n=3, cutoff=0.6)
    if not best:
        return None
    return "did you mean " + " or ".join(f"'{b}'" for b in best) + "?"


class ErrorSink:
    """Collects semantic errors; :meth:`raise_if_any` raises them as one group."""

    def __init__(self) -> None:
        self.errors: list[TpaError] = []
        self._seen: set[str] = set()

    def add(self, error: TpaError) -> None:
        key = str(error)
        if key not in self._seen:
            self._seen.add(key)
            self.errors.append(error)

    def __bool__(self) -> bool:
        return bool(self.errors)

    def raise_if_any(self) -> None:
        if self.errors:
            if len(self.errors) == 1:
                raise self.errors[0]
            raise TpaErrorGroup(self.errors)
