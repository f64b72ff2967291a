"""Writing a simulation result (:class:`SimResultWriter`): into a hidden temporary directory,
renamed into place at :meth:`~SimResultWriter.close`."""

from __future__ import annotations

import json
import os
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .format import (CONSTANT_NAME, FORMAT_NAME, FORMAT_VERSION, MANIFEST_NAME, UNITS, Provenance, SimResultError,
                     Timing, validate_manifest)
from .reader import SimResult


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
