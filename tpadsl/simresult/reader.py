"""Reading a simulation result lazily, one frame at a time (:class:`SimResult`)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from .format import (MANIFEST_NAME, MeshFrame, ObjectKind, ParticleFrame, ParticleSet, Provenance, SimObject,
                     SimResultError, Timing, Topology, validate_manifest)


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
