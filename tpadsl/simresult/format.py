"""The simulation-result format's types, provenance, naming and manifest schema (see
:mod:`tpadsl.simresult`)."""

from __future__ import annotations

import datetime as _dt
import enum
import hashlib
import json
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TpaError

FORMAT_NAME = "tpadsl.simresult"
FORMAT_VERSION = 1
MANIFEST_NAME = "result.json"
CONSTANT_NAME = "constant.npz"
UNITS = {"length": "m", "time": "s", "mass": "kg"}


class SimResultError(TpaError):
    """A simulation result is malformed, incomplete, or written inconsistently."""


class ObjectKind(str, enum.Enum):
    """How an object's state is stored."""

    MESH = "mesh"
    PARTICLES = "particles"


class Topology(str, enum.Enum):
    """Whether a mesh keeps its faces (stored once) or remeshes every frame (faces per frame)."""

    CONSTANT = "constant"
    VARYING = "varying"


@dataclass(frozen=True, slots=True, kw_only=True)
class SimObject:
    """One object of a result; ``id`` matches the scene's object id.

    Counts are ``None`` where they vary over frames (varying topology, particles created or
    removed) or do not apply to the kind.
    """

    id: str
    kind: ObjectKind
    static: bool = False
    topology: Topology | None = None
    n_vertices: int | None = None
    n_faces: int | None = None
    n_particles: int | None = None
    velocities: bool = False


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MeshFrame:
    """A triangle mesh at one frame: vertices float32 ``(V, 3)`` [m], faces int32 ``(F, 3)``."""

    obj_id: str
    vertices: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ParticleFrame:
    """One object's particles at one frame: positions ``(N, 3)`` [m], velocities [m/s] or None."""

    obj_id: str
    positions: np.ndarray
    velocities: np.ndarray | None = None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ParticleSet:
    """All particles of a frame in one array; ``object_ids[object_index[p]]`` owns particle p."""

    positions: np.ndarray
    velocities: np.ndarray | None
    object_index: np.ndarray
    object_ids: tuple[str, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Timing:
    """Cost and stepping: ``wall_s`` [s] of simulation, ``substeps`` per frame, step ``dt`` [s]."""

    wall_s: float
    substeps: int
    dt: float


def tool_version() -> str:
    """The installed tpadsl version, or ``"0+unknown"`` when running from a bare checkout."""
    from importlib import metadata

    try:
        return metadata.version("tpadsl")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@dataclass(frozen=True, slots=True, kw_only=True)
class Provenance:
    """Who made a result: simulator name/version, device (``cpu``/``cuda:N``), scene hash.

    ``scene_sha256`` is :func:`hash_scene` of the scene dict; ``created`` is ISO 8601 UTC.
    """

    simulator: str
    simulator_version: str
    device: str
    scene_sha256: str
    tool_version: str = field(default_factory=tool_version)
    created: str = field(default_factory=_utc_now)


def hash_scene(scene) -> str:
    """SHA-256 (hex) of the scene's canonical JSON: sorted keys, compact separators, UTF-8.
    ``scene`` is a :class:`~tpadsl.scene.Scene` or its dict (same hash)."""
    if hasattr(scene, "to_json"):
        scene = scene.to_json()
    text = json.dumps(scene, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def result_dir(out_dir: str | os.PathLike[str]) -> Path:
    """The conventional result directory of a scene's output directory: ``<out>/sim``."""
    return Path(out_dir) / "sim"


def split_particles(
    values: np.ndarray, object_index: np.ndarray, object_ids: tuple[str, ...] | list[str]
) -> dict[str, np.ndarray]:
    """Split one per-particle array (positions, velocities) by owner, keeping particle order.

    ``object_index[p]`` is the position in ``object_ids`` of particle p's object; this turns
    a solver's single particle array into the per-object mappings :meth:`write_frame` takes.
    """
    values = np.asarray(values)
    index = np.asarray(object_index)
    return {oid: values[index == k] for k, oid in enumerate(object_ids)}


# ---- schema -------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _validator():
    from importlib import resources

    import jsonschema

    text = resources.files("tpadsl.schemas").joinpath("simresult.schema.json").read_text("utf-8")
    schema = json.loads(text)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def validate_manifest(doc: Any, *, source: str) -> None:
    """Check a manifest against the JSON Schema and its cross-field rules.

    Raises :class:`SimResultError` whose message starts with ``source`` (the file's path).
    """
    from jsonschema.exceptions import best_match

    version = doc.get("version") if isinstance(doc, dict) else None
    if isinstance(version, int) and version > FORMAT_VERSION:
        raise SimResultError(f"{source}: format version {version} is newer than this tpadsl "
                             f"reads ({FORMAT_VERSION}); upgrade tpadsl")
    error = best_match(_validator().iter_errors(doc))
    if error is not None:
        where = "/".join(str(p) for p in error.absolute_path) or "(top level)"
        raise SimResultError(f"{source}: invalid simulation result manifest at {where}: "
                             f"{error.message}")
    n = doc["n_frames"]
    for key in ("frame_times", "frame_files"):
        if len(doc[key]) != n:
            raise SimResultError(f"{source}: {key} has {len(doc[key])} entries, n_frames is {n}")
    times = doc["frame_times"]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise SimResultError(f"{source}: frame_times must increase strictly")
    ids = [o["id"] for o in doc["objects"]]
    if len(set(ids)) != len(ids):
        raise SimResultError(f"{source}: object ids are not unique: {ids}")
