"""Finding the program an untrusted scene file was sampled from.

A scene file names its grammar (``ir.source``) and records the IR hash. The file may come from
anywhere, so the source it names is only a hint: it is read only if it is a ``.tpa`` or ``.json``
file inside the trusted roots (the scene's directory tree, the working directory, ``-I`` and
``TPADSL_PATH`` directories, the packaged grammars), a regular file within the size limits; the
program compiled from it is used only if its IR hash is the one the scene records. Errors about a
candidate say where it failed, never what it contains.
"""

from __future__ import annotations

from pathlib import Path

from .confine import Roots, env_search_path, packaged_grammars
from .errors import SceneFormatError, TpaError, TpaErrorGroup


def source_roots(scene_path: Path, include=()) -> Roots:
    """Where a scene file's ``ir.source`` may lie."""
    return Roots.of(Path(scene_path).parent, Path.cwd(), *include, *env_search_path(), packaged_grammars())


def _first_position(e: TpaError) -> str:
    first = e.errors[0] if isinstance(e, TpaErrorGroup) else e
    return f" (first error at {first.span})" if first.span else ""


def _candidate_problem(c: str, roots: Roots) -> str | None:
    """Why a recorded source may not be read, or None when it may."""
    p = Path(c)
    if p.suffix not in (".tpa", ".json"):
        return "not a .tpa or .json file"
    if not p.exists():
        return "missing"
    if not roots.contains(p):
        return "outside the trusted directories: pass it with --ir or -I"
    return None


def trusted_program(want: str, source, scene_path, load, *, ir_path=None, include=()):
    """The Program with IR hash ``want`` that the scene file ``scene_path`` was sampled from.

    ``load(path, include)`` compiles a .tpa file or reads an IR file. ``ir_path`` (``--ir``, named
    by the user) is trusted as a location; otherwise the scene's ``source``, then the ``ir.json``
    beside it. In every case the IR hash must be ``want``.
    """
    scene_path = Path(scene_path)
    roots = source_roots(scene_path, include)
    tried = []
    if ir_path:
        cands = [(str(ir_path), True)]
    else:
        cands = [(source, False), (str(scene_path.parent / "ir.json"), True)]
    for c, trusted_place in cands:
        if not c:
            continue
        problem = None if trusted_place and Path(c).exists() else \
            ("missing" if trusted_place else _candidate_problem(c, roots))
        if problem:
            tried.append(f"{c} ({problem})")
            continue
        try:
            prog = load(c, include)
        except TpaError as e:
            msg = e.message if trusted_place else f"cannot be loaded{_first_position(e)}"
            tried.append(f"{c} ({msg})")
            continue
        if prog.hash == want:
            return prog
        tried.append(f"{c} (IR hash {prog.hash[:19]}..., the scene needs {want[:19]}...)")
    raise SceneFormatError(f"{scene_path}: cannot find the grammar this scene was sampled from; tried "
                           + "; ".join(tried), hint="pass it with --ir")
