"""Particles for MPM: a mesh's interior filled on a regular grid at a given spacing.

A grid point is inside when the mesh's generalised winding number there is at least 1/2 (Warp's
fast winding number on the CPU by default; an exact numpy evaluation with ``method="numpy"``),
which also works for meshes with small holes. Each particle stands for one grid cell: its volume
is ``spacing**3`` [m^3] and its mass ``density * spacing**3`` [kg], so ``count * spacing**3``
approximates the mesh volume with an error that shrinks with the spacing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import AssetError, MeshDegenerateError

MAX_PARTICLES = 20_000_000


@dataclass(frozen=True, slots=True, kw_only=True)
class Particles:
    """``positions`` (n, 3) [m], ``volumes`` (n,) [m^3], ``masses`` (n,) [kg], grid ``spacing`` [m]."""

    positions: np.ndarray
    volumes: np.ndarray
    masses: np.ndarray
    spacing: float
    density: float

    @property
    def count(self) -> int:
        return len(self.positions)

    def total_volume(self) -> float:
        return float(self.volumes.sum())

    def total_mass(self) -> float:
        return float(self.masses.sum())

    def jittered(self, rng: np.random.Generator, amount: float = 0.25) -> "Particles":
        """A copy with each particle moved uniformly within ``amount * spacing`` per axis
        (breaks the grid's regularity, which MPM can imprint on fractures)."""
        d = rng.uniform(-amount, amount, size=self.positions.shape) * self.spacing
        return Particles(positions=self.positions + d, volumes=self.volumes, masses=self.masses,
                         spacing=self.spacing, density=self.density)

    def to_arrays(self) -> dict:
        return {"positions": self.positions, "volumes": self.volumes, "masses": self.masses}


def grid_points(lo, hi, spacing: float) -> np.ndarray:
    """Cell centres of a grid of cell size ``spacing`` covering [lo, hi], centred on the box."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    n = np.maximum(np.ceil((hi - lo) / spacing).astype(np.int64), 1)
    total = int(np.prod(n))
    if total > MAX_PARTICLES * 4:
        raise AssetError(f"particle spacing {spacing:g} m is too fine for a box of {np.round(hi - lo, 4).tolist()} m "
                         f"({total} grid cells)")
    start = (lo + hi) / 2 - (n - 1) * spacing / 2
    axes = [start[i] + spacing * np.arange(n[i]) for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def winding_numbers_numpy(vertices, faces, points, *, chunk: int = 2_000_000) -> np.ndarray:
    """Exact generalised winding number of each point (van Oosterom-Strackee solid angles / 4 pi)."""
    v = np.asarray(vertices, dtype=np.float64)
    tri = v[np.asarray(faces)]
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty(len(pts))
    step = max(1, chunk // max(len(tri), 1))
    for s in range(0, len(pts), step):
        p = pts[s:s + step, None, None, :]
        r = tri[None, :, :, :] - p                     # (P, F, 3, 3)
        ln = np.linalg.norm(r, axis=-1)                # (P, F, 3)
        a, b, c = r[..., 0, :], r[..., 1, :], r[..., 2, :]
        la, lb, lc = ln[..., 0], ln[..., 1], ln[..., 2]
        det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pfi,pfi->pf", a, b) * lc + np.einsum("pfi,pfi->pf", b, c) * la
               + np.einsum("pfi,pfi->pf", c, a) * lb)
        out[s:s + step] = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
    return out


def inside(vertices, faces, points, *, method: str = "warp") -> np.ndarray:
    """Boolean inside test (winding number >= 1/2) of ``points`` against a triangle mesh."""
    if method == "warp":
        from ._warp import signed_distance
        return signed_distance(vertices, faces, points) < 0
    if method == "numpy":
        return winding_numbers_numpy(vertices, faces, points) >= 0.5
    raise AssetError(f"unknown inside-test method '{method}' (warp or numpy)")


def fill(vertices, faces, *, spacing: float, density: float = 1000.0, method: str = "warp",
         name: str = "<mesh>") -> Particles:
    """Particles filling the interior of a triangle mesh (world coordinates [m])."""
    if not (np.isfinite(spacing) and spacing > 0):
        raise AssetError(f"particle spacing must be positive, got {spacing}")
    if not (np.isfinite(density) and density > 0):
        raise AssetError(f"density must be positive, got {density}")
    v = np.asarray(vertices, dtype=np.float64)
    pts = grid_points(v.min(axis=0), v.max(axis=0), spacing)
    keep = inside(v, faces, pts, method=method)
    pos = pts[keep]
    if len(pos) == 0:
        raise MeshDegenerateError(f"{name}: no particle inside the mesh at spacing {spacing:g} m "
                                  f"(too thin for the spacing, or not a closed surface)")
    if len(pos) > MAX_PARTICLES:
        raise AssetError(f"{name}: {len(pos)} particles at spacing {spacing:g} m (at most {MAX_PARTICLES})")
    vol = np.full(len(pos), spacing ** 3)
    return Particles(positions=pos, volumes=vol, masses=vol * density, spacing=float(spacing),
                     density=float(density))
