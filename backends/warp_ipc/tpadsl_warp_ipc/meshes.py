"""Structured tet meshes of boxes (analytic set-ups, tests and benchmarks)."""

from __future__ import annotations

import numpy as np

# six tets per cube cell sharing the diagonal 0-7 (Kuhn subdivision), corners as bits (x, y, z)
_KUHN = np.array([[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]])


def box_tets(lo, hi, n) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices [m], tets (positively oriented), outward surface faces) of the box lo..hi
    split into n = (nx, ny, nz) cells (an int for all three), six tets per cell."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    n = np.broadcast_to(np.asarray(n, int), (3,))
    axes = [np.linspace(lo[a], hi[a], n[a] + 1) for a in range(3)]
    x = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    vid = np.arange(len(x)).reshape(n[0] + 1, n[1] + 1, n[2] + 1)
    i, j, k = (a.ravel() for a in np.meshgrid(*(np.arange(m) for m in n), indexing="ij"))
    corners = np.stack([vid[i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)] for c in range(8)], 1)
    tets = corners[:, _KUHN].reshape(-1, 4)
    a, b, c, d = (x[tets[:, m]] for m in range(4))
    neg = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    return x, tets.astype(np.int64), boundary_faces(tets)


def boundary_faces(tets: np.ndarray) -> np.ndarray:
    """Triangles belonging to exactly one tet, outward for positively oriented tets."""
    faces = np.concatenate([tets[:, [0, 2, 1]], tets[:, [0, 1, 3]], tets[:, [0, 3, 2]],
                            tets[:, [1, 2, 3]]])
    _, inv, cnt = np.unique(np.sort(faces, 1), axis=0, return_inverse=True, return_counts=True)
    return faces[cnt[inv.reshape(-1)] == 1].astype(np.int64)


def box_surface(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, outward faces) of a box surface (12 triangles), for static obstacles."""
    x, tets, faces = box_tets(lo, hi, 1)
    return x, faces
