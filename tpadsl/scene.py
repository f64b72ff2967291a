"""Scene files: the JSON record of one sampled scene, its schema, reading and writing.

A scene file holds the whole parse tree (every feature's label and value), the dynamic model
(name, variants, relation, roles) with every constraint and its operands' final values, the
simulator family, the seed, index, attempts, IR hash and tool version: enough to replay it.
"""

from __future__ import annotations

import json
import os
import tempfile
from importlib import resources
from pathlib import Path

from .errors import SceneFormatError

SCENE_FORMAT = "tpadsl.scene"
SCENE_FORMAT_VERSION = 1


# ---- files --------------------------------------------------------------------------------------
def dumps(scene: dict) -> str:
    """The canonical text of a scene file (what replay reproduces byte for byte)."""
    return json.dumps(scene, ensure_ascii=False, allow_nan=False, separators=(",", ":")) + "\n"


def scene_filename(index: int) -> str:
    return f"scene_{index:06d}.json"


def write_atomic(path: Path, text: str) -> None:
    """Write a file so that readers never see half of it."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def load_schema() -> dict:
    return json.loads(resources.files("tpadsl.schemas").joinpath("scene.schema.json").read_text("utf-8"))


_VALIDATOR = None


def validate(scene: dict, *, source: str = "<scene>") -> None:
    """Raise :class:`SceneFormatError` when a scene does not match the schema."""
    global _VALIDATOR
    import jsonschema
    if _VALIDATOR is None:
        _VALIDATOR = jsonschema.Draft202012Validator(load_schema())
    errs = sorted(_VALIDATOR.iter_errors(scene), key=lambda e: list(e.path))
    if errs:
        e = errs[0]
        where = "/".join(str(p) for p in e.path) or "(top)"
        raise SceneFormatError(f"{source}: invalid scene at {where}: {e.message}")


def read_scene(path) -> dict:
    """Read and validate a scene file."""
    from .jsonfile import read_json
    p = Path(path)
    data = read_json(p, what="scene file")
    if not isinstance(data, dict) or data.get("format") != SCENE_FORMAT:
        raise SceneFormatError(f"{p}: not a tpadsl scene file")
    validate(data, source=str(p))
    return data


def _find_node(tree: dict, node_id) -> dict | None:
    stack = [tree]
    while node_id is not None and stack:
        n = stack.pop()
        if n.get("id") == node_id:
            return n
        stack.extend(n.get("children", ()))
    return None


def render_output(scene: dict) -> dict:
    """Render settings the grammar gave the scene's Render node in an ``Output`` attribute
    (features ``views``, ``resolution`` [px], ``samples``, ``engine``), those present only."""
    render = _find_node(scene.get("tree") or {}, scene.get("render"))
    features = ((render or {}).get("attributes") or {}).get("Output") or {}
    out = {}
    for key, kind in (("views", int), ("resolution", int), ("samples", int), ("engine", str)):
        f = features.get(key)
        if f is None or f.get("value") is None:
            continue
        try:
            out[key] = kind(f["value"])
        except (TypeError, ValueError):
            raise SceneFormatError(f"Render.Output.{key}: expected {kind.__name__}, got {f['value']!r}") from None
    return out
