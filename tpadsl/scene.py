"""Scenes: the typed :class:`Scene` every consumer reads, and scene files (schema, reading,
writing).

A scene file holds the whole parse tree (every feature's label and value), the dynamic model
(name, variants, relation, roles) with every constraint and its operands' final values, the
simulator family, the seed, index, attempts, IR hash and tool version: enough to replay it.

:meth:`Scene.from_file` / :meth:`Scene.from_json` are the one place a scene is loaded and
validated (JSON Schema, then references and values); :meth:`Scene.to_json` gives back the dict
the file holds, so ``dumps(Scene.from_json(d).to_json()) == dumps(d)``. The component types
are in :mod:`tpadsl.scenetypes` and re-exported here.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Mapping

from .errors import SceneFormatError
from .scenecodec import scene_from_json, scene_to_json
from .scenetypes import (DEFAULT_DOMAIN, Constraint, Domain, DynamicModel, Environment, Feature, Node, Operand,
                         OperandRef, Provenance, Relabel, RenderSettings, SceneObject, Vec3)

__all__ = ["SCENE_FORMAT", "SCENE_FORMAT_VERSION", "Scene", "DEFAULT_DOMAIN", "Constraint", "Domain", "DynamicModel",
           "Environment", "Feature", "Node", "Operand", "OperandRef", "Provenance", "Relabel", "RenderSettings",
           "SceneObject", "Vec3", "dumps", "scene_filename", "write_atomic", "load_schema", "validate",
           "read_scene", "render_output", "as_scene", "scene_dict"]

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


def as_scene(scene, *, source: str = "<scene>") -> Scene:
    """``scene`` as a :class:`Scene` (a scene dict is validated and typed)."""
    return scene if isinstance(scene, Scene) else Scene.from_json(scene, source=source)


def scene_dict(scene) -> dict:
    """``scene`` as the dict of its file: for code that has not moved to :class:`Scene` yet."""
    return scene.to_json() if isinstance(scene, Scene) else scene


def render_output(scene) -> dict:
    """The render settings a scene's ``Render.Output`` features ask for (``views``,
    ``resolution`` [px], ``samples``, ``engine``), those present only; ``scene`` is a
    :class:`Scene` or a scene dict."""
    if not isinstance(scene, Scene):
        scene = Scene.from_json(scene)
    return scene.render.output()


# ---- the typed scene ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class Scene:
    """One sampled scene (see :func:`tpadsl.scene.Scene.from_file`). Every consumer reads this."""

    provenance: Provenance
    domain: Domain
    simulator: str | None     # simulator family, e.g. "mpm", "ipc"
    environment: Environment
    render: RenderSettings
    objects: tuple[SceneObject, ...]
    dynamic: DynamicModel
    reassigned: tuple[Relabel, ...]
    tree: Node
    _by_id: Mapping[str, SceneObject] = field(default_factory=dict, repr=False, compare=False)

    def object(self, object_id: str) -> SceneObject:
        """The object with id ``object_id`` (KeyError if none)."""
        return self._by_id[object_id]

    def node(self, node_id: str) -> Node | None:
        return next((n for n in self.tree.walk() if n.id == node_id), None)

    def role(self, name: str) -> SceneObject:
        """The object playing role ``name`` of the dynamic model."""
        return self._by_id[self.dynamic.roles[name]]

    @property
    def targets(self) -> tuple[SceneObject, ...]:
        return tuple(o for o in self.objects if o.pool == "target")

    @property
    def colliders(self) -> tuple[SceneObject, ...]:
        """Objects that do not move under the simulation: static or from the collision pool."""
        return tuple(o for o in self.objects if o.static or o.pool == "collision")

    def feature_keys(self) -> set[str]:
        """Every "Attribute.feature" any node of the scene has."""
        return {k for n in self.tree.walk() for k, _ in n.features()}

    # -- JSON at the edge --
    @classmethod
    def from_file(cls, path) -> Scene:
        """Read, validate and type a scene file."""
        from .jsonfile import read_json
        p = Path(path)
        return cls.from_json(read_json(p, what="scene file"), source=str(p))

    @classmethod
    def from_json(cls, data, *, source: str = "<scene>") -> Scene:
        """Validate a scene dict (schema, then ids, references and values) and type it; raises
        :class:`~tpadsl.errors.SceneFormatError` naming ``source`` and the bad field."""
        if not isinstance(data, dict) or data.get("format") != SCENE_FORMAT:
            raise SceneFormatError(f"{source}: not a tpadsl scene file (format {SCENE_FORMAT!r})")
        validate(data, source=source)
        return scene_from_json(cls, data, source)

    def to_json(self) -> dict:
        """The scene file's dict (what :func:`dumps` writes)."""
        return scene_to_json(self)
