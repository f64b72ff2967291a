"""Normalisation: make a shape's geometry agree with the scene file.

Two steps. :func:`canonicalize` turns a source mesh into the *canonical* mesh: its ``up`` axis
rotated to +y (scenes are y-up), its axis-aligned bounding box (AABB) centred at the origin and
uniformly scaled so that its largest extent is 1. Expensive artefacts (tet meshes, SDFs) are made
once per canonical mesh and cached. :func:`placement` then maps the canonical mesh into the scene:

- the scene's ``binds.size`` is the full AABB extents ``[sx, sy, sz]`` in metres and
  ``binds.position`` the AABB centre;
- the mesh is scaled *uniformly* (no distortion) by ``scale = min_i(size_i / extent_i)`` so that
  its AABB fits inside the box and touches it along at least one axis, then centred at
  ``position``. For a cube-like shape and an isotropic size the AABB equals the box; for a
  non-cubic mesh (a torus, a capsule) the actual extents, ``Placement.extents``, are smaller
  along the other axes: the AABB centre still equals ``position``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import AssetError

_UP_ROT = {  # rotation taking the named axis to +y
    "y": np.eye(3),
    "-y": np.diag([1.0, -1.0, -1.0]),
    "z": np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),
    "-z": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),
    "x": np.array([[0, 1.0, 0], [-1.0, 0, 0], [0, 0, 1.0]]),
    "-x": np.array([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]]),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class Placement:
    """Where a canonical mesh goes: ``x_world = scale * x_canonical + position`` [m].

    ``size``: the box the scene asked for; ``extents``: the placed mesh's actual AABB extents
    (<= size per axis, equal along the limiting one); ``position``: the AABB centre.
    """

    scale: float
    position: tuple[float, float, float]
    size: tuple[float, float, float]
    extents: tuple[float, float, float]

    def apply(self, points) -> np.ndarray:
        """Canonical points (n, 3) to world points [m]."""
        return np.asarray(points, dtype=np.float64) * self.scale + np.asarray(self.position)

    @property
    def bottom(self) -> float:
        """Lowest y of the placed mesh [m] (above the floor by ``(size.y - extents.y) / 2``
        for a mesh flatter than its box placed "on ground")."""
        return self.position[1] - self.extents[1] / 2

    def to_dict(self) -> dict:
        return {"scale": self.scale, "position": list(self.position), "size": list(self.size),
                "extents": list(self.extents)}


def canonicalize(mesh, *, up: str = "y"):
    """The canonical copy of ``mesh``: ``up`` axis to +y, AABB centred, largest extent 1."""
    if up not in _UP_ROT:
        raise AssetError(f"unknown up axis '{up}' (one of {', '.join(_UP_ROT)})")
    m = mesh.copy()
    v = np.asarray(m.vertices, dtype=np.float64) @ _UP_ROT[up].T
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = (v - (lo + hi) / 2) / float(np.max(hi - lo))
    m.vertices = v
    return m


def placement(canonical_extents, *, size, position) -> Placement:
    """The :class:`Placement` fitting a canonical mesh of ``canonical_extents`` into the scene box."""
    ext = np.asarray(canonical_extents, dtype=np.float64)
    size = np.asarray(size, dtype=np.float64).reshape(-1)
    pos = np.asarray(position, dtype=np.float64).reshape(-1)
    if size.shape != (3,) or pos.shape != (3,):
        raise AssetError(f"an object's size and position are 3-vectors, got size={size.tolist()} "
                         f"position={pos.tolist()}")
    if not (np.all(np.isfinite(size)) and np.all(size > 0)):
        raise AssetError(f"an object's size must be positive, got {size.tolist()}")
    if not np.all(np.isfinite(pos)):
        raise AssetError(f"an object's position must be finite, got {pos.tolist()}")
    safe = np.where(ext > 0, ext, np.inf)
    scale = float(np.min(size / safe))
    return Placement(scale=scale, position=tuple(pos.tolist()), size=tuple(size.tolist()),
                     extents=tuple((ext * scale).tolist()))
