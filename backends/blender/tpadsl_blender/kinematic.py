"""A kinematic stand-in simulation: rigid surfaces moved ballistically, for previews and tests.

Not a physics simulator (no contacts between objects): each object's surface is placed at its
initial position and moved by ``x(t) = x0 + v0 t + g t^2 / 2`` until it rests on the floor
(its lowest point at y = 0, then it stays). Static and collision objects never move. Written in
the real simulation-result format with :class:`tpadsl.simresult.SimResultWriter`, so the
renderer reads it like any simulator's output.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from tpadsl.simresult import Provenance, SimResult, SimResultWriter, hash_scene, result_dir

from .plan import RenderError, scene_looks

NAME, VERSION = "tpadsl-blender-kinematic", "0.1.0"


def _unit_shape(shape_id: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices in the unit cube [-0.5, 0.5]^3 (largest extent 1) and faces of a shape id,
    from the shared shape library (the one the simulators use)."""
    from tpadsl.assets.shapes import generate

    m = generate(shape_id)
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int32)


def object_surface(obj: Mapping[str, Any], scene=None) -> tuple[np.ndarray, np.ndarray]:
    """An object's surface at its initial state: vertices [m] (world) and faces.

    Placed by the shared asset library (:func:`tpadsl.assets.prepare_object`, as the
    simulators place it) when ``scene`` (a :class:`tpadsl.scene.Scene`) is given and the
    library is installed; else a unit shape scaled by ``size`` about ``position``.
    """
    if scene is not None:
        try:
            from tpadsl.assets import prepare_object
        except ImportError:
            prepare_object = None
        if prepare_object is not None:
            surf = prepare_object(scene.object(obj["id"]), scene=scene, kind="surface").artefact
            return np.asarray(surf.vertices, np.float64), np.asarray(surf.faces, np.int32)
    v, f = _unit_shape(obj["shape"])
    return v * np.asarray(obj["size"]) + np.asarray(obj["position"]), f


def write_kinematic_result(scene, out_dir: str | Path, *,
                           n_frames: int | None = None, fps: float | None = None,
                           gravity: float = 9.81, overwrite: bool = False) -> SimResult:
    """Write ``<out_dir>/sim`` for ``scene``: ballistic rigid motion resting on the floor.

    ``n_frames`` defaults to the scene's Env Temporal.total_frames (or 48), ``fps`` [1/s] to
    Temporal.fps; ``gravity`` [m/s^2] pulls along -y. ``scene``: a :class:`tpadsl.scene.Scene`
    (or a scene file's dict, validated and typed here).
    """
    from tpadsl.scene import as_scene

    t0 = time.perf_counter()
    scene = as_scene(scene)
    looks = scene_looks(scene)
    fps = float(fps or looks["fps"])
    if n_frames is None:
        n_frames = looks["total_frames"]
    if n_frames < 1 or not fps > 0:
        raise RenderError(f"kinematic result needs n_frames >= 1 and fps > 0, got "
                          f"{n_frames}, {fps}")
    prov = Provenance(simulator=NAME, simulator_version=VERSION, device="cpu",
                      scene_sha256=hash_scene(scene))
    g = np.array([0.0, -gravity, 0.0])
    with SimResultWriter(result_dir(out_dir), fps=fps, provenance=prov, overwrite=overwrite,
                         parameters={"model": "ballistic rigid, rests on the floor, no contacts",
                                     "gravity": g.tolist()}) as w:
        moving = {}
        for obj in looks["objects"]:
            v, f = object_surface(obj, scene)
            still = obj["static"] or not np.any(obj["velocity"]) and v[:, 1].min() <= 1e-6
            if still:
                w.add_mesh(obj["id"], faces=f, vertices=v, static=True)
            else:
                w.add_mesh(obj["id"], faces=f)
                moving[obj["id"]] = (v, np.asarray(obj["velocity"], float))
        landed: dict[str, np.ndarray] = {}
        for i in range(n_frames):
            t = i / fps
            verts = {}
            for oid, (v, vel) in moving.items():
                if oid in landed:
                    verts[oid] = landed[oid]
                    continue
                x = v + vel * t + 0.5 * g * t * t
                low = x[:, 1].min()
                if low < 0 and i > 0:    # landed: lift onto the floor and stay there
                    x[:, 1] -= low
                    landed[oid] = x
                verts[oid] = x
            w.write_frame(vertices=verts)
        w.set_timing(wall_s=time.perf_counter() - t0, substeps=1, dt=1.0 / fps)
    return w.close()
