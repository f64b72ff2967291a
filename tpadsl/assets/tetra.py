"""Tetrahedral meshes for IPC, made with fTetWild (through ``pytetwild``).

fTetWild is robust to non-watertight, self-intersecting and non-manifold input: it builds a
volume mesh inside an envelope of the input surface and keeps the tets whose generalised winding
number says "inside". The result here is re-oriented so that every tet has positive volume
(``det(b-a, c-a, d-a) > 0``), with unreferenced vertices dropped and its boundary surface extracted
(outward-facing triangles, for rendering and for IPC contact).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .errors import AssetToolError, MeshDegenerateError

_CALLS = 0


def ftetwild_calls() -> int:
    """How many times this process has run fTetWild (cache hits do not run it)."""
    return _CALLS


@dataclass(frozen=True, slots=True, kw_only=True)
class TetQuality:
    """fTetWild settings. ``edge_length_fac``: target edge length over the bounding-box diagonal;
    ``epsilon``: envelope size over the diagonal (how far the tet surface may stray)."""

    edge_length_fac: float = 0.05
    epsilon: float = 1e-3
    optimize: bool = True
    stop_energy: float = 10.0
    num_opt_iter: int = 80
    max_faces: int = 5000      # denser inputs are first decimated (quadric error) to this many triangles

    def to_dict(self) -> dict:
        return asdict(self)


# Presets per size label of the grammar's Shape.size feature: larger objects get relatively
# finer meshes, so that the absolute edge length stays within about 1-2 cm. "coarse" is for tests
# and previews.
QUALITY: dict[str, TetQuality] = {
    "coarse": TetQuality(edge_length_fac=0.12, epsilon=2e-3, optimize=False, max_faces=3000),
    "Small": TetQuality(edge_length_fac=0.08),
    "Medium": TetQuality(edge_length_fac=0.065),
    "Large": TetQuality(edge_length_fac=0.05),
    "SuperLarge": TetQuality(edge_length_fac=0.04),
}
DEFAULT_QUALITY = "Medium"


def quality_for(label_or_quality) -> TetQuality:
    """A :class:`TetQuality` from a preset name (a size label, "coarse") or itself."""
    if isinstance(label_or_quality, TetQuality):
        return label_or_quality
    if label_or_quality is None:
        return QUALITY[DEFAULT_QUALITY]
    q = QUALITY.get(label_or_quality)
    if q is None:
        from .errors import AssetError
        raise AssetError(f"unknown tet quality preset '{label_or_quality}' (one of {', '.join(QUALITY)})")
    return q


@dataclass(frozen=True, slots=True, kw_only=True)
class TetMesh:
    """A tetrahedral mesh: ``vertices`` (n, 3) float64 [m in a placed mesh], ``tets`` (m, 4)
    int32 with positive orientation, ``surface_faces`` (k, 3) int32 outward boundary triangles
    indexing ``vertices``."""

    vertices: np.ndarray
    tets: np.ndarray
    surface_faces: np.ndarray

    def tet_volumes(self) -> np.ndarray:
        """Signed volume of every tet [m^3], all positive."""
        return signed_volumes(self.vertices, self.tets)

    def volume(self) -> float:
        return float(self.tet_volumes().sum())

    def transformed(self, scale: float, translation) -> "TetMesh":
        return TetMesh(vertices=self.vertices * scale + np.asarray(translation, dtype=np.float64),
                       tets=self.tets, surface_faces=self.surface_faces)

    def to_arrays(self) -> dict:
        return {"vertices": self.vertices, "tets": self.tets, "surface_faces": self.surface_faces}


def signed_volumes(vertices, tets) -> np.ndarray:
    a, b, c, d = (vertices[tets[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


def boundary_faces(tets: np.ndarray) -> np.ndarray:
    """Triangles that belong to exactly one tet, oriented outward (tets positively oriented)."""
    faces = np.concatenate([tets[:, [0, 2, 1]], tets[:, [0, 1, 3]], tets[:, [0, 3, 2]], tets[:, [1, 2, 3]]])
    key = np.sort(faces, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return np.ascontiguousarray(faces[counts[inv.reshape(-1)] == 1], dtype=np.int32)


def decimate(vertices, faces, max_faces: int):
    """The surface with at most ``max_faces`` triangles (quadric decimation, fast-simplification).

    fTetWild's running time grows quickly with the input's triangle count (on 2 cores the
    13k-triangle cheburashka takes about 280 s at the Medium preset, 46 s decimated to 5000; the
    70k-triangle bunny several minutes even coarse), while its envelope (``epsilon``) already lets
    the surface move; decimating first keeps the volume within a fraction of a percent.
    """
    faces = np.asarray(faces)
    if max_faces <= 0 or len(faces) <= max_faces:
        return vertices, faces
    try:
        import fast_simplification
    except ImportError:
        return vertices, faces
    v, f = fast_simplification.simplify(np.asarray(vertices, dtype=np.float64), faces.astype(np.int32),
                                        target_reduction=1.0 - max_faces / len(faces))
    return v, f


def tetrahedralize(vertices, faces, quality: TetQuality, *, name: str = "<mesh>") -> TetMesh:
    """Run fTetWild on a triangle surface; ``name`` appears in errors."""
    global _CALLS
    try:
        import pytetwild
    except ImportError as exc:
        raise AssetToolError("tetrahedral meshes need fTetWild: pip install pytetwild pyvista") from exc
    vertices, faces = decimate(vertices, faces, quality.max_faces)
    _CALLS += 1
    try:
        v, t = pytetwild.tetrahedralize(
            np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int32),
            edge_length_fac=quality.edge_length_fac, epsilon=quality.epsilon, optimize=quality.optimize,
            stop_energy=quality.stop_energy, num_opt_iter=quality.num_opt_iter, quiet=True)
    except Exception as exc:  # noqa: BLE001 - the C++ wrapper raises RuntimeError/ValueError
        raise AssetToolError(f"{name}: fTetWild failed: {type(exc).__name__}: {exc}") from exc
    v = np.asarray(v, dtype=np.float64)
    t = np.asarray(t, dtype=np.int64)
    if len(t) == 0:
        raise MeshDegenerateError(f"{name}: fTetWild found no interior (the surface encloses no volume)")
    vol = signed_volumes(v, t)
    if np.sum(vol < 0) > np.sum(vol > 0):  # fTetWild's orientation convention is the opposite one
        t = t[:, [0, 2, 1, 3]]
        vol = -vol
    tiny = 1e-12 * float(np.max(np.ptp(v, axis=0))) ** 3
    if np.any(vol < -tiny):
        raise AssetToolError(f"{name}: fTetWild returned {int(np.sum(vol < -tiny))} inverted tets")
    t = t[vol > tiny]
    used, t = np.unique(t, return_inverse=True)
    t = t.reshape(-1, 4).astype(np.int32)
    v = v[used]
    return TetMesh(vertices=v, tets=t, surface_faces=boundary_faces(t))
