"""From a scene file (dict) to IPC bodies, walls and settings: the one place that reads scenes.

Reads the environment node (Boundary.boundary / condition / friction, ExternalForce.force_value,
Temporal.total_frames / fps), the domain, and every object's binds (position, size, material),
Physics features (youngs_modulus, poisson_ratio, density, friction) and initial velocity.
Elastic objects become tet meshes (tpadsl.assets, kind "tet"), rigid ones affine bodies on their
tet mesh, static collision objects obstacles on their surface mesh (kind "surface").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from tpadsl.backends import BackendError

from .contacts import Walls
from .system import AFFINE, ELASTIC, STATIC, Body

ELASTIC_NAMES = {"elastic", "jelly"}
RIGID_NAMES = {"rigid"}
_DEFAULTS = {ELASTIC: (1e5, 0.35, 1000.0), AFFINE: (1e9, 0.25, 1000.0)}


@dataclass(slots=True)
class SceneSetup:
    bodies: list
    walls: Walls
    accel: np.ndarray
    fps: float
    n_frames: int
    domain_lo: np.ndarray
    domain_hi: np.ndarray

    @property
    def diagonal(self) -> float:
        return float(np.linalg.norm(self.domain_hi - self.domain_lo))


def _nodes(tree) -> dict:
    out, stack = {}, [tree]
    while stack:
        n = stack.pop()
        if isinstance(n, Mapping):
            if "id" in n:
                out[str(n["id"])] = n
            stack.extend(n.get("children", ()) or ())
    return out


def _features(node) -> dict:
    return {a: {f: (v.get("value") if isinstance(v, Mapping) else v) for f, v in (fs or {}).items()}
            for a, fs in ((node or {}).get("attributes") or {}).items()}


def _vec(v, what):
    try:
        a = np.asarray(v, float).reshape(3)
    except (TypeError, ValueError):
        raise BackendError(f"scene: {what} must be 3 numbers, got {v!r}") from None
    if not np.isfinite(a).all():
        raise BackendError(f"scene: {what} is not finite: {v!r}")
    return a


def walls_for(boundary: str, condition: str, friction: float, lo, hi) -> Walls:
    """The floor (y = lo_y) or the six faces of the domain box as inward half-spaces."""
    normals, offsets = [[0.0, 1.0, 0.0]], [lo[1]]
    if boundary == "box":
        for a in (0, 2):
            n = np.zeros(3); n[a] = 1
            normals += [n.tolist(), (-n).tolist()]
            offsets += [lo[a], -hi[a]]
        normals.append([0.0, -1.0, 0.0]); offsets.append(-hi[1])
    return Walls(normals=np.array(normals), offsets=np.array(offsets, float), friction=friction,
                 condition=condition)


def read_scene(scene: Mapping[str, Any], *, geometry=None) -> SceneSetup:
    """Bodies and settings of a scene; ``geometry(obj, kind)`` returns a tet mesh (kind "tet")
    or surface (kind "surface") for a scene object (default: tpadsl.assets)."""
    if not isinstance(scene, Mapping) or not isinstance(scene.get("objects"), list):
        raise BackendError("scene: not a tpadsl scene (no 'objects' list)")
    geometry = geometry or _asset_geometry(scene)
    nodes = _nodes(scene.get("tree") or {})
    env = _features(nodes.get(str(scene.get("environment", ""))))
    dom = scene.get("domain") or {"min": [-1.5, 0.0, -1.5], "max": [1.5, 3.0, 1.5]}
    lo, hi = _vec(dom.get("min"), "domain.min"), _vec(dom.get("max"), "domain.max")
    if not (hi > lo).all():
        raise BackendError(f"scene: empty domain {lo.tolist()} .. {hi.tolist()}")
    bnd = env.get("Boundary", {})
    boundary = str(bnd.get("boundary", "floor")).lower()
    condition = str(bnd.get("condition", "separate")).lower()
    if boundary not in ("box", "floor") or condition not in ("sticky", "slip", "separate"):
        raise BackendError(f"scene: Boundary {boundary!r}/{condition!r} is not box|floor and "
                           f"sticky|slip|separate")
    friction = float(bnd.get("friction", 0.0) or 0.0)
    accel = _vec(env.get("ExternalForce", {}).get("force_value", [0, -9.81, 0]), "ExternalForce.force_value")
    tmp = env.get("Temporal", {})
    fps, n_frames = float(tmp.get("fps", 24.0) or 24.0), int(tmp.get("total_frames", 48) or 48)
    if not (fps > 0 and n_frames >= 1):
        raise BackendError(f"scene: Temporal fps={fps}, total_frames={n_frames} are invalid")
    bodies = [_body(o, i, nodes, friction, geometry) for i, o in enumerate(scene["objects"])]
    if all(b.kind == STATIC for b in bodies):
        raise BackendError("scene: no dynamic object to simulate")
    return SceneSetup(bodies=bodies, walls=walls_for(boundary, condition, friction, lo, hi),
                      accel=accel, fps=fps, n_frames=n_frames, domain_lo=lo, domain_hi=hi)


def _body(o, i, nodes, wall_friction, geometry) -> Body:
    oid = str(o.get("id", f"object_{i}"))
    binds = o.get("binds") or {}
    phys = _features(nodes.get(oid)).get("Physics", {})
    mu = float(phys["friction"]) if phys.get("friction") is not None else wall_friction
    if o.get("static") or o.get("pool") == "collision":
        v, f = geometry(o, "surface")
        return Body(id=oid, kind=STATIC, vertices=v, faces=f, friction=mu)
    name = str(binds.get("material", phys.get("material", ""))).lower()
    if name in ELASTIC_NAMES:
        kind = ELASTIC
    elif name in RIGID_NAMES:
        kind = AFFINE
    else:
        raise BackendError(f"scene: object {oid!r} has material {name!r}; IPC simulates "
                           f"{', '.join(sorted(ELASTIC_NAMES | RIGID_NAMES))}")
    e, nu, rho = _DEFAULTS[kind]
    e = float(phys.get("youngs_modulus") or e)
    nu = float(phys.get("poisson_ratio") if phys.get("poisson_ratio") is not None else nu)
    rho = float(phys.get("density") or rho)
    if not (e > 0 and rho > 0 and -1 < nu < 0.5):
        raise BackendError(f"scene: object {oid!r}: non-physical E={e} Pa, nu={nu}, rho={rho}")
    v, t, f = geometry(o, "tet")
    return Body(id=oid, kind=kind, vertices=v, faces=f, tets=t, youngs=e, poisson=nu, density=rho,
                velocity=_vec(o.get("velocity", [0, 0, 0]), f"{oid}.velocity"), friction=mu)


def _asset_geometry(scene):
    def geometry(obj, kind):
        from tpadsl.assets import AssetError, prepare_object

        try:
            art = prepare_object(obj, scene=scene, kind=kind).artefact
        except AssetError as exc:
            raise BackendError(f"warp-ipc: object {obj.get('id')!r}: {exc}") from exc
        if kind == "surface":
            return np.asarray(art.vertices, float), np.asarray(art.faces, np.int64)
        return (np.asarray(art.vertices, float), np.asarray(art.tets, np.int64),
                np.asarray(art.surface_faces, np.int64))
    return geometry
