"""Where tpadsl may read on a file's behalf: a set of root directories.

An ``import`` in a .tpa file, and the ``ir.source`` an (untrusted) scene file names, resolve only
inside declared roots: the directory tree of the file the user named, the ``-I`` directories,
``TPADSL_PATH`` entries and the packaged grammars. Paths are compared after resolving symbolic
links, so neither ``..`` nor a link can leave a root; ``/proc``, ``/sys`` and ``/dev`` are never
inside one.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .files import is_pseudo


def packaged_grammars() -> Path:
    return Path(str(resources.files("tpadsl.grammar"))).resolve()


def env_search_path() -> list[Path]:
    """``TPADSL_PATH`` entries (``os.pathsep``-separated directories)."""
    return [Path(p) for p in os.environ.get("TPADSL_PATH", "").split(os.pathsep) if p]


@dataclass(frozen=True, slots=True)
class Roots:
    """Resolved directories a path must lie in."""

    dirs: tuple[Path, ...]

    @classmethod
    def of(cls, *dirs) -> Roots:
        out = []
        for d in dirs:
            if d is None:
                continue
            r = Path(os.path.realpath(d))
            if not is_pseudo(r) and r not in out:
                out.append(r)
        return cls(tuple(out))

    @classmethod
    def for_file(cls, path, search_path=()) -> Roots:
        """The roots of a program whose top file is ``path``: its directory tree, the search path
        (``-I`` and ``TPADSL_PATH``) and the packaged grammars."""
        top = Path(os.path.realpath(path)).parent if path is not None else None
        return cls.of(top, *search_path, *env_search_path(), packaged_grammars())

    def contains(self, path) -> bool:
        """Whether ``path`` (after resolving links) lies inside one of the roots."""
        real = Path(os.path.realpath(path))
        if is_pseudo(real):
            return False
        return any(real == d or d in real.parents for d in self.dirs)

    def describe(self) -> str:
        return ", ".join(str(d) for d in self.dirs[:5]) + (" ..." if len(self.dirs) > 5 else "")
