"""Particles filling analytic shapes (box, ellipsoid, cylinder, capsule, cone, torus).

Particles sit on a regular lattice of spacing ``h`` (``dx / ppc``) clipped by the shape's
signed distance function, each carrying the volume ``h^3`` [m^3]. Used for scene objects with
``geometry="analytic"`` (without tpadsl.assets, which fills the actual meshes) and for analytic
test set-ups (blocks, columns).
"""

from __future__ import annotations

import numpy as np

from .boundaries import sdf_distance

# scene shape symbol -> analytic SDF; generated meshes are approximated by their primitive
SHAPE_SDF = {
    "cube": "box", "box": "box", "gen:box_rounded": "box",
    "sphere": "ellipsoid", "gen:icosphere": "ellipsoid", "ellipsoid": "ellipsoid",
    "cylinder": "cylinder", "gen:capsule": "capsule", "capsule": "capsule",
    "gen:cone": "cone", "cone": "cone", "gen:torus": "torus", "torus": "torus",
}


def sdf_kind(shape: str) -> str:
    """The analytic SDF used for a scene shape symbol; unknown symbols fall back to a box."""
    return SHAPE_SDF.get(str(shape), "box")


def shape_sdf(kind: str, points: np.ndarray, half: np.ndarray, *, device: str = "cpu") -> np.ndarray:
    """Signed distance [m] of ``points`` (shape frame, (N, 3)) to shape ``kind``."""
    return sdf_distance(kind, points, half=half, device=device)


def lattice(lo, hi, h: float) -> np.ndarray:
    """Cell centres of a lattice of spacing ``h`` [m] covering the box ``lo``..``hi``."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    n = np.maximum(np.round((hi - lo) / h).astype(int), 1)
    step = (hi - lo) / n
    axes = [lo[a] + (np.arange(n[a]) + 0.5) * step[a] for a in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g


def fill_box(lo, hi, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Particles filling an axis-aligned box exactly: positions [m] and volumes [m^3]."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    x = lattice(lo, hi, h)
    vol = np.full(len(x), np.prod(hi - lo) / len(x))
    return x, vol


def fill_shape(shape: str, center, size, h: float, *, device: str = "cpu"):
    """Particles filling scene shape ``shape`` of full extents ``size`` [m] at ``center``.

    Volumes are scaled so that the particles' total volume is the shape's volume as resolved
    by the lattice; a shape smaller than one lattice cell gets one particle.
    """
    center, size = np.asarray(center, np.float64), np.asarray(size, np.float64)
    kind = sdf_kind(shape)
    half = 0.5 * size
    if kind == "box":
        x, vol = fill_box(center - half, center + half, h)
        return x, vol
    q = lattice(-half, half, h)
    inside = shape_sdf(kind, q, half, device=device) <= 0.0
    q = q[inside]
    if len(q) == 0:
        q = np.zeros((1, 3))
    return q + center, np.full(len(q), h ** 3)
