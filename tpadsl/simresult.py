"""The simulation-result format: what simulators write and renderers read.

A result is a directory, by convention ``<out>/sim/`` (see :func:`result_dir`)::

    result.json           manifest, validated by tpadsl/schemas/simresult.schema.json
    constant.npz          arrays that never change: faces of constant-topology meshes,
                          vertices / positions of static objects
    frames/000000.npz     one file per frame: everything that moves

Units are SI throughout: metres, seconds, kilograms. Arrays are float32 ``(N, 3)`` for
positions, vertices and velocities [m, m/s] and int32 ``(F, 3)`` for triangle faces. Keys in
the ``.npz`` files are ``o{k}_vertices``, ``o{k}_faces``, ``o{k}_positions`` and
``o{k}_velocities`` where ``k`` is the object's index in the manifest's ``objects`` list.

:class:`SimResultWriter` writes into a hidden temporary directory next to the target and
renames it into place at :meth:`~SimResultWriter.close`, so a crash never leaves a directory
that looks like a complete result. :meth:`SimResult.open` reads lazily, one frame at a time.
See docs/backends.md for every field.
"""

from __future__ import annotations

import datetime as _dt
import enum
import hashlib
import json
import os
import shutil
import uuid
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from .errors import TpaError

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


def hash_scene(scene: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the scene's canonical JSON: sorted keys, compact separators, UTF-8."""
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


# ---- reader -------------------------------------------------------------------------------


def _object_from_json(o: Mapping[str, Any]) -> SimObject:
    topo = o.get("topology")
    return SimObject(
        id=o["id"], kind=ObjectKind(o["kind"]), static=o["static"],
        topology=Topology(topo) if topo else None, n_vertices=o.get("n_vertices"),
        n_faces=o.get("n_faces"), n_particles=o.get("n_particles"),
        velocities=o.get("velocities", False),
    )


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise SimResultError(f"{path}: cannot read arrays: {exc}") from exc
    for a in arrays.values():
        a.setflags(write=False)
    return arrays


class SimResult:
    """A simulation result on disk, read lazily; open with :meth:`SimResult.open`."""

    __slots__ = ("path", "_doc", "objects", "_constant")

    def __init__(self, path: Path, doc: dict[str, Any]):
        self.path = path
        self._doc = doc
        self.objects: tuple[SimObject, ...] = tuple(_object_from_json(o) for o in doc["objects"])
        self._constant: dict[str, np.ndarray] | None = None

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> SimResult:
        """Open a result directory (or its ``result.json``); validates the manifest only."""
        path = Path(path)
        if path.name == MANIFEST_NAME and path.is_file():
            path = path.parent
        manifest = path / MANIFEST_NAME
        try:
            text = manifest.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise SimResultError(f"{manifest}: no simulation result here (missing "
                                 f"{MANIFEST_NAME})") from None
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SimResultError(f"{manifest}:{exc.lineno}:{exc.colno}: invalid JSON: "
                                 f"{exc.msg}") from None
        validate_manifest(doc, source=str(manifest))
        return cls(path, doc)

    # -- metadata --
    @property
    def meta(self) -> dict[str, Any]:
        """The whole manifest as a JSON dict (a copy)."""
        return json.loads(json.dumps(self._doc))

    @property
    def n_frames(self) -> int:
        return self._doc["n_frames"]

    def __len__(self) -> int:
        return self.n_frames

    @property
    def fps(self) -> float:
        """Output frame rate [1/s]."""
        return self._doc["fps"]

    @property
    def times(self) -> np.ndarray:
        """Simulated time of each frame [s], float64 ``(n_frames,)``."""
        return np.asarray(self._doc["frame_times"], dtype=np.float64)

    @property
    def timing(self) -> Timing:
        return Timing(**self._doc["timing"])

    @property
    def parameters(self) -> dict[str, Any]:
        """Simulator parameters used (SI units), as written by the simulator."""
        return self.meta["parameters"]

    @property
    def provenance(self) -> Provenance:
        p = self._doc["provenance"]
        return Provenance(simulator=p["simulator"]["name"],
                          simulator_version=p["simulator"]["version"], device=p["device"],
                          scene_sha256=p["scene_sha256"], tool_version=p["tool"]["version"],
                          created=p["created"])

    def object(self, obj_id: str) -> SimObject:
        for o in self.objects:
            if o.id == obj_id:
                return o
        raise KeyError(obj_id)

    # -- frames --
    def _constant_arrays(self) -> dict[str, np.ndarray]:
        if self._constant is None:
            self._constant = _load_npz(self.path / self._doc["constant_file"])
        return self._constant

    def frame(self, i: int) -> dict[str, MeshFrame | ParticleFrame]:
        """State of every object at frame ``i`` (negative counts from the end), by object id."""
        n = self.n_frames
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range for {n} frames")
        i %= n
        file = self.path / self._doc["frame_files"][i]
        if not file.is_file():
            raise SimResultError(f"{file}: frame {i} is missing")
        sources = {False: (_load_npz(file), file),
                   True: (self._constant_arrays(), self.path / self._doc["constant_file"])}

        def get(k: int, what: str, constant: bool, optional: bool = False):
            arrays, where = sources[constant]
            key = f"o{k}_{what}"
            if key in arrays:
                return arrays[key]
            if optional:
                return None
            raise SimResultError(f"{where}: missing array {key!r} ({what} of "
                                 f"{self.objects[k].id!r})")

        out: dict[str, MeshFrame | ParticleFrame] = {}
        for k, obj in enumerate(self.objects):
            if obj.kind is ObjectKind.MESH:
                out[obj.id] = MeshFrame(
                    obj_id=obj.id, vertices=get(k, "vertices", obj.static),
                    faces=get(k, "faces", obj.topology is Topology.CONSTANT))
            else:
                out[obj.id] = ParticleFrame(
                    obj_id=obj.id, positions=get(k, "positions", obj.static),
                    velocities=get(k, "velocities", obj.static, not obj.velocities))
        return out

    def frames(self) -> Iterator[dict[str, MeshFrame | ParticleFrame]]:
        """Every frame in order, loaded one at a time."""
        for i in range(self.n_frames):
            yield self.frame(i)

    def particles(self, i: int) -> ParticleSet:
        """Every particle object's particles at frame ``i`` in one array, with owner indices."""
        parts = [p for p in self.frame(i).values() if isinstance(p, ParticleFrame)]
        ids = tuple(p.obj_id for p in parts)
        pos = [p.positions for p in parts]
        index = [np.full(len(p.positions), k, dtype=np.int32) for k, p in enumerate(parts)]
        vel = None
        if parts and all(p.velocities is not None for p in parts):
            vel = np.concatenate([p.velocities for p in parts])
        return ParticleSet(
            positions=np.concatenate(pos) if pos else np.zeros((0, 3), np.float32),
            velocities=vel,
            object_index=np.concatenate(index) if index else np.zeros(0, np.int32),
            object_ids=ids,
        )


# ---- writer -------------------------------------------------------------------------------


def _points(a: Any, what: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float32)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise SimResultError(f"{what}: expected an (N, 3) array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise SimResultError(f"{what}: contains NaN or infinite values")
    return arr


def _faces(a: Any, n_vertices: int | None, what: str) -> np.ndarray:
    arr = np.asarray(a)
    if arr.ndim != 2 or arr.shape[1] != 3 or (arr.size and arr.dtype.kind not in "iu"):
        raise SimResultError(f"{what}: expected an (F, 3) integer array, got "
                             f"{arr.dtype} {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.int32)
    if arr.size and (arr.min() < 0 or (n_vertices is not None and arr.max() >= n_vertices)):
        raise SimResultError(f"{what}: vertex index out of range [0, {n_vertices})")
    return arr


@dataclass(slots=True)
class _Slot:
    spec: dict[str, Any]
    counts: set[int] = field(default_factory=set)
    n_faces: set[int] = field(default_factory=set)


class SimResultWriter:
    """Write a result frame by frame; the directory appears only at :meth:`close`.

    Declare objects (:meth:`add_mesh`, :meth:`add_particles`) before the first
    :meth:`write_frame`, call :meth:`set_timing`, then :meth:`close`. Used as a context
    manager, an exception discards everything written. ``fps`` is the output frame rate [1/s].
    """

    def __init__(self, path: str | os.PathLike[str], *, fps: float, provenance: Provenance,
                 parameters: Mapping[str, Any] | None = None, overwrite: bool = False,
                 compress: bool = False):
        self.path = Path(path)
        if not (fps > 0 and np.isfinite(fps)):
            raise SimResultError(f"fps must be positive, got {fps}")
        if self.path.exists() and not overwrite:
            raise SimResultError(f"{self.path}: already exists (pass overwrite=True to replace)")
        self.fps = float(fps)
        self.provenance = provenance
        try:
            self.parameters = json.loads(json.dumps(dict(parameters or {}), allow_nan=False))
        except (TypeError, ValueError) as exc:
            raise SimResultError(f"parameters are not plain JSON: {exc}") from None
        self._overwrite = overwrite
        self._save = np.savez_compressed if compress else np.savez
        self._slots: dict[str, _Slot] = {}
        self._constant: dict[str, np.ndarray] = {}
        self._times: list[float] = []
        self._files: list[str] = []
        self._timing: Timing | None = None
        self._result: SimResult | None = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp_name = f".{self.path.name}.tmp-{uuid.uuid4().hex[:12]}"
        self._tmp: Path | None = self.path.parent / tmp_name
        (self._tmp / "frames").mkdir(parents=True)

    def __enter__(self) -> SimResultWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # -- declaring objects --
    def _declare(self, obj_id: str, spec: dict[str, Any]) -> int:
        if self._tmp is None:
            raise SimResultError(f"{self.path}: writer is closed")
        if self._times:
            raise SimResultError(f"object {obj_id!r}: declare objects before the first frame")
        if obj_id in self._slots:
            raise SimResultError(f"object {obj_id!r} declared twice")
        self._slots[obj_id] = _Slot(spec={"id": obj_id, **spec})
        return len(self._slots) - 1

    def add_mesh(self, obj_id: str, *, faces: Any = None, vertices: Any = None,
                 static: bool = False) -> None:
        """Declare a triangle mesh.

        With ``faces`` the topology is constant (faces stored once, vertices every frame);
        without, faces come with every frame (e.g. marching-cubes fluid surfaces). A
        ``static`` mesh gives ``faces`` and ``vertices`` [m] here and never again.
        """
        what = f"mesh {obj_id!r}"
        if static and (faces is None or vertices is None):
            raise SimResultError(f"{what}: a static mesh needs faces and vertices")
        if not static and vertices is not None:
            raise SimResultError(f"{what}: vertices go in write_frame unless static=True")
        v = _points(vertices, f"{what} vertices") if static else None
        f = None
        if faces is not None:
            f = _faces(faces, None if v is None else len(v), f"{what} faces")
        k = self._declare(obj_id, {
            "kind": "mesh", "static": static,
            "topology": "constant" if f is not None else "varying",
            "n_vertices": None if v is None else len(v),
            "n_faces": None if f is None else len(f),
        })
        if f is not None:
            self._constant[f"o{k}_faces"] = f
        if v is not None:
            self._constant[f"o{k}_vertices"] = v

    def add_particles(self, obj_id: str, *, velocities: bool = False, positions: Any = None,
                      static: bool = False) -> None:
        """Declare a particle object; ``velocities`` [m/s] then come with every frame.

        A ``static`` object gives its ``positions`` [m] here and never again.
        """
        what = f"particles {obj_id!r}"
        if static != (positions is not None):
            raise SimResultError(f"{what}: positions are given here exactly when static=True")
        if static and velocities:
            raise SimResultError(f"{what}: static particles have no velocities")
        x = _points(positions, f"{what} positions") if static else None
        k = self._declare(obj_id, {"kind": "particles", "static": static,
                                   "n_particles": None if x is None else len(x),
                                   "velocities": velocities})
        if x is not None:
            self._constant[f"o{k}_positions"] = x

    # -- frames --
    def write_frame(self, *, time: float | None = None,
                    vertices: Mapping[str, Any] | None = None,
                    faces: Mapping[str, Any] | None = None,
                    positions: Mapping[str, Any] | None = None,
                    velocities: Mapping[str, Any] | None = None) -> int:
        """Write the next frame and return its index.

        ``time`` [s] defaults to ``index / fps``. Every non-static object appears: meshes in
        ``vertices`` [m] (and ``faces`` when their topology varies), particle objects in
        ``positions`` [m] (and ``velocities`` [m/s] when declared).
        """
        if self._tmp is None:
            raise SimResultError(f"{self.path}: writer is closed")
        index = len(self._times)
        t = index / self.fps if time is None else float(time)
        if not np.isfinite(t) or (self._times and t <= self._times[-1]):
            raise SimResultError(f"frame {index}: time {t} s must be finite and after "
                                 f"{self._times[-1] if self._times else '-inf'} s")
        given = {"vertices": dict(vertices or {}), "faces": dict(faces or {}),
                 "positions": dict(positions or {}), "velocities": dict(velocities or {})}
        arrays: dict[str, np.ndarray] = {}
        for k, (oid, slot) in enumerate(self._slots.items()):
            arrays.update(self._frame_arrays(k, oid, slot, given, f"frame {index}"))
        for what, m in given.items():
            if m:
                raise SimResultError(f"frame {index}: unexpected {what} for "
                                     f"{sorted(m)} (static, undeclared, or wrong kind)")
        name = f"frames/{index:06d}.npz"
        with open(self._tmp / name, "wb") as fh:
            self._save(fh, **arrays)
        self._times.append(t)
        self._files.append(name)
        return index

    def _frame_arrays(self, k: int, oid: str, slot: _Slot, given: dict[str, dict],
                      where: str) -> dict[str, np.ndarray]:
        spec = slot.spec
        if spec["static"]:
            return {}
        what = f"{where}: {spec['kind']} {oid!r}"
        if spec["kind"] == "mesh":
            if oid not in given["vertices"]:
                raise SimResultError(f"{what}: no vertices given")
            v = _points(given["vertices"].pop(oid), f"{what} vertices")
            slot.counts.add(len(v))
            out = {f"o{k}_vertices": v}
            if spec["topology"] == "constant":
                f = self._constant[f"o{k}_faces"]
                if f.size and f.max() >= len(v):
                    raise SimResultError(f"{what}: {len(v)} vertices, but faces index "
                                         f"vertex {f.max()}")
            else:
                if oid not in given["faces"]:
                    raise SimResultError(f"{what}: varying topology needs faces every frame")
                f = _faces(given["faces"].pop(oid), len(v), f"{what} faces")
                slot.n_faces.add(len(f))
                out[f"o{k}_faces"] = f
            return out
        if oid not in given["positions"]:
            raise SimResultError(f"{what}: no positions given")
        x = _points(given["positions"].pop(oid), f"{what} positions")
        slot.counts.add(len(x))
        out = {f"o{k}_positions": x}
        if spec["velocities"]:
            if oid not in given["velocities"]:
                raise SimResultError(f"{what}: velocities declared but not given")
            vel = _points(given["velocities"].pop(oid), f"{what} velocities")
            if vel.shape != x.shape:
                raise SimResultError(f"{what}: velocities {vel.shape} do not match positions "
                                     f"{x.shape}")
            out[f"o{k}_velocities"] = vel
        return out

    def set_timing(self, *, wall_s: float, substeps: int, dt: float) -> None:
        """Record wall time [s] spent simulating, substeps per frame and the time step [s]."""
        self._timing = Timing(wall_s=float(wall_s), substeps=int(substeps), dt=float(dt))

    # -- finishing --
    def _manifest(self) -> dict[str, Any]:
        objects = []
        for slot in self._slots.values():
            o = dict(slot.spec)
            if not o["static"]:
                count = next(iter(slot.counts)) if len(slot.counts) == 1 else None
                if o["kind"] == "mesh":
                    o["n_vertices"] = count
                    if o["topology"] == "varying":
                        o["n_faces"] = next(iter(slot.n_faces)) if len(slot.n_faces) == 1 else None
                else:
                    o["n_particles"] = count
            objects.append(o)
        p = self.provenance
        assert self._timing is not None
        return {
            "format": FORMAT_NAME, "version": FORMAT_VERSION, "units": dict(UNITS),
            "fps": self.fps, "n_frames": len(self._times), "frame_times": list(self._times),
            "frame_files": list(self._files), "constant_file": CONSTANT_NAME,
            "objects": objects,
            "timing": {"wall_s": self._timing.wall_s, "substeps": self._timing.substeps,
                       "dt": self._timing.dt},
            "parameters": self.parameters,
            "provenance": {
                "simulator": {"name": p.simulator, "version": p.simulator_version},
                "device": p.device, "scene_sha256": p.scene_sha256,
                "tool": {"name": "tpadsl", "version": p.tool_version}, "created": p.created,
            },
        }

    def close(self) -> SimResult:
        """Finish: write the manifest, move the result into place, and return it opened."""
        if self._result is not None:
            return self._result
        if self._tmp is None:
            raise SimResultError(f"{self.path}: writer was aborted")
        try:
            if not self._times:
                raise SimResultError(f"{self.path}: no frames written")
            if self._timing is None:
                raise SimResultError(f"{self.path}: set_timing() was not called")
            doc = self._manifest()
            validate_manifest(doc, source=str(self.path / MANIFEST_NAME))
            with open(self._tmp / CONSTANT_NAME, "wb") as fh:
                self._save(fh, **self._constant)
            with open(self._tmp / MANIFEST_NAME, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=2, allow_nan=False)
                fh.write("\n")
                fh.flush()
                os.fsync(fh.fileno())
            self._move_into_place()
        except BaseException:
            self.abort()
            raise
        self._tmp = None
        self._result = SimResult(self.path, doc)
        return self._result

    def _move_into_place(self) -> None:
        assert self._tmp is not None
        old = None
        if self.path.exists():
            if not self._overwrite:
                raise SimResultError(f"{self.path}: appeared while writing; not replaced")
            old = self.path.parent / f".{self.path.name}.old-{uuid.uuid4().hex[:12]}"
            os.rename(self.path, old)
        os.rename(self._tmp, self.path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def abort(self) -> None:
        """Discard everything written; the target directory is left untouched."""
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None
