"""What bounds the material: walls of the domain and colliders (analytic shapes or sampled SDF
grids), their boundary codes, host-side distances through the kernels' own SDF function, and
Warp's initialisation (shared by the solver, surfaces and particle filling)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

BC_CODES = {"sticky": 0, "slip": 1, "separate": 2}
SDF_CODES = {"box": 0, "ellipsoid": 1, "sphere": 1, "cylinder": 2, "capsule": 3, "cone": 4,
             "torus": 5, "grid": 6}


def init_warp(cache_dir=None):
    """Import warp with its kernel cache in ``cache_dir`` (default tpadsl.paths.cache_dir("warp"))."""
    import warp as wp

    if not getattr(wp, "_tpadsl_mpm_init", False):
        from tpadsl.paths import cache_dir as tp_cache

        wp.config.kernel_cache_dir = str(cache_dir or tp_cache("warp"))
        wp.config.quiet = True
        wp.init()
        wp._tpadsl_mpm_init = True
    return wp


def sdf_distance(shape: str, points, *, center=(0.0, 0.0, 0.0), half=(1.0, 1.0, 1.0),
                 values=None, dims=(2, 2, 2), spacing: float = 1.0,
                 device: str = "cpu") -> np.ndarray:
    """Signed distance [m] of ``points`` (N, 3) to an analytic ``shape`` in SDF_CODES of
    half extents ``half`` centred at ``center``, or to a sampled grid (``shape="grid"``,
    ``values`` flat, x slowest, first node at ``center``), through kernels.mpm_collider_sdf."""
    wp = init_warp()
    from . import kernels as K

    pts = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3), np.float32)
    vals = np.zeros(1, np.float32) if values is None else np.asarray(values, np.float32)
    out = wp.zeros(len(pts), dtype=float, device=device)
    if len(pts):
        wp.launch(K.mpm_collider_distance, dim=len(pts), device=device, inputs=[
            wp.array(pts, dtype=wp.vec3, device=device), SDF_CODES[shape],
            wp.vec3(*np.asarray(center, np.float64)), wp.vec3(*np.asarray(half, np.float64)),
            float(spacing), wp.vec3i(*dims), 0, wp.array(vals, dtype=float, device=device),
            out])
    return out.numpy().astype(np.float64)


@dataclass(frozen=True, slots=True, kw_only=True)
class Collider:
    """A static SDF collider: an analytic ``shape`` in SDF_CODES with centre and half extents
    [m], or ``shape="grid"`` with ``grid`` a sampled SDF (``values[i, j, k]`` [m], negative
    inside, at ``origin + spacing * (i, j, k)``; e.g. ``tpadsl.assets.SdfGrid``), whose
    ``center`` is the grid's origin and ``half`` its half extents. ``mesh`` (vertices, faces)
    is the surface written to results (else marching cubes of the SDF)."""

    shape: str
    center: tuple[float, float, float]
    half: tuple[float, float, float]
    condition: str = "slip"
    friction: float = 0.0
    grid: Any = None
    mesh: Any = None
    id: str = ""

    def sdf_arrays(self) -> tuple[np.ndarray, tuple[int, int, int], float]:
        """(flat float32 values, node counts, spacing [m]) of a grid collider as the kernels
        read them (x slowest); a placeholder for analytic shapes."""
        if self.shape != "grid":
            return np.zeros(1, np.float32), (2, 2, 2), 1.0
        values = np.ascontiguousarray(self.grid.values, np.float32)
        return values.ravel(), tuple(int(n) for n in values.shape), float(self.grid.spacing)

    def distance(self, points: np.ndarray, *, device: str = "cpu") -> np.ndarray:
        """Signed distance [m] of world ``points`` (N, 3): the grid update's own function."""
        values, dims, h = self.sdf_arrays()
        return sdf_distance(self.shape, points, center=self.center, half=self.half,
                            values=values, dims=dims, spacing=h, device=device)

    @classmethod
    def from_grid(cls, grid, *, condition: str = "slip", friction: float = 0.0, mesh=None,
                  id: str = ""):
        values = np.asarray(grid.values)
        if values.ndim != 3 or min(values.shape) < 2:
            raise ValueError(f"an SDF grid needs at least 2 nodes per axis, got {values.shape}")
        origin = np.asarray(grid.origin, np.float64)
        half = 0.5 * float(grid.spacing) * (np.asarray(values.shape) - 1)
        return cls(shape="grid", center=tuple(origin), half=tuple(half), condition=condition,
                   friction=friction, grid=grid, mesh=mesh, id=id)


@dataclass(frozen=True, slots=True, kw_only=True)
class Walls:
    """Axis-aligned walls at ``lo``/``hi`` [m]; ``active`` flags (x-, x+, y-, y+, z-, z+).

    ``condition`` (sticky / slip / separate) and Coulomb ``friction`` apply to every wall, or
    per wall when given as 6-tuples in the same order.
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    active: tuple[bool, ...] = (True,) * 6
    condition: str | tuple[str, ...] = "slip"
    friction: float | tuple[float, ...] = 0.0

    def per_face(self) -> tuple[list[int], list[float]]:
        cond = [self.condition] * 6 if isinstance(self.condition, str) else list(self.condition)
        fr = [self.friction] * 6 if np.isscalar(self.friction) else list(self.friction)
        return [BC_CODES[c] for c in cond], [float(f) for f in fr]
