"""Signed distance grids for static colliders (MPM boundaries, IPC obstacles).

Distances are exact (closest point on the triangles); the sign is the generalised winding
number, negative inside. The grid is a node-centred regular grid over the mesh's bounding box
padded on every side; :meth:`SdfGrid.sample` interpolates trilinearly and, outside the grid,
adds the distance to the grid box (a conservative positive value).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import AssetError


@dataclass(frozen=True, slots=True, kw_only=True)
class SdfGrid:
    """``values[i, j, k]`` [m] at ``origin + spacing * (i, j, k)``; negative inside."""

    values: np.ndarray
    origin: np.ndarray
    spacing: float

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.values.shape)

    @property
    def upper(self) -> np.ndarray:
        return self.origin + self.spacing * (np.asarray(self.values.shape) - 1)

    def sample(self, points) -> np.ndarray:
        """Trilinearly interpolated signed distance at ``points`` (n, 3) [m]."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = np.asarray(self.values.shape)
        g = (p - self.origin) / self.spacing
        gc = np.clip(g, 0, n - 1)
        i0 = np.minimum(np.floor(gc).astype(np.int64), n - 2)
        t = gc - i0
        out = np.zeros(len(p))
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    w = (np.where(dx, t[:, 0], 1 - t[:, 0]) * np.where(dy, t[:, 1], 1 - t[:, 1])
                         * np.where(dz, t[:, 2], 1 - t[:, 2]))
                    out += w * self.values[i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz]
        outside = np.linalg.norm((g - gc) * self.spacing, axis=1)
        return out + outside

    def transformed(self, scale: float, translation) -> "SdfGrid":
        """The grid of the mesh scaled by ``scale`` then moved by ``translation``."""
        return SdfGrid(values=self.values * scale, origin=self.origin * scale + np.asarray(translation),
                       spacing=self.spacing * scale)

    def to_arrays(self) -> dict:
        return {"values": self.values, "origin": self.origin, "spacing": np.array(self.spacing)}


def compute(vertices, faces, *, resolution: int = 64, padding: float = 0.1, method: str = "warp") -> SdfGrid:
    """The SDF of a triangle mesh on a grid of ``resolution`` nodes along its longest padded axis.

    ``padding``: margin added on each side, as a fraction of the longest extent.
    """
    if not (isinstance(resolution, (int, np.integer)) and 4 <= resolution <= 1024):
        raise AssetError(f"SDF resolution must be an integer in [4, 1024], got {resolution!r}")
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    pad = padding * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    h = float(np.max(hi - lo)) / (resolution - 1)
    n = np.maximum(np.ceil((hi - lo) / h).astype(np.int64) + 1, 2)
    origin = (lo + hi) / 2 - h * (n - 1) / 2
    axes = [origin[i] + h * np.arange(n[i]) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if method == "warp":
        from ._warp import signed_distance
        d = signed_distance(v, faces, pts)
    elif method == "numpy":
        d = signed_distance_numpy(v, faces, pts)
    else:
        raise AssetError(f"unknown SDF method '{method}' (warp or numpy)")
    return SdfGrid(values=d.reshape(tuple(n)).astype(np.float32), origin=origin, spacing=h)


def signed_distance_numpy(vertices, faces, points) -> np.ndarray:
    """Exact signed distance with trimesh's closest point and the exact winding number (slow)."""
    import trimesh

    from .particles import winding_numbers_numpy
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    _, dist, _ = trimesh.proximity.closest_point(mesh, points)
    sign = np.where(winding_numbers_numpy(vertices, faces, points) >= 0.5, -1.0, 1.0)
    return sign * dist
