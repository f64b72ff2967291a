"""Affine body dynamics for stiff objects (Lan, Kaufman, Li, Jiang, Yang 2022).

A body's material points move as x = p + A xbar (xbar: rest position relative to the centre of
mass). Its 12 DOFs are stored as four 3-vectors (p, a0, a1, a2), a_j the columns of A, so a
point is sum_k w_k q_k with scalar weights w = (1, xbar_0, xbar_1, xbar_2): every vertex
position is linear in the DOFs, trajectories stay linear, and CCD stays exact.
Rigidity comes from the orthogonality potential kappa V |A^T A - I|_F^2 [J] with kappa the
object's Young's modulus [Pa] (stiff: 1e8 .. 1e11 Pa).
"""

from __future__ import annotations

import numpy as np


def mass_properties(x: np.ndarray, tets: np.ndarray, density: float):
    """(mass [kg], centre of mass [m], second moment S = int rho xbar xbar^T [kg m^2],
    volume [m^3]) of a tet mesh, exact for linear tets."""
    a = x[tets]
    vol = np.einsum("ni,ni->n", np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]), a[:, 3] - a[:, 0]) / 6
    v = float(vol.sum())
    com = (vol[:, None] * a.mean(1)).sum(0) / v
    b = a - com
    sb = b.sum(1)
    s = (vol[:, None, None] / 20.0 * (np.einsum("nki,nkj->nij", b, b)
                                      + np.einsum("ni,nj->nij", sb, sb))).sum(0)
    return density * v, com, density * s, v


def weights(xbar: np.ndarray) -> np.ndarray:
    """(n, 4) node weights (1, xbar) of points at rest offsets xbar (n, 3)."""
    return np.concatenate([np.ones((len(xbar), 1)), xbar], 1)


def orthogonality(a: np.ndarray, kappa_v: float, *, derivatives=True):
    """Energy [J], gradient (3, 3) (w.r.t. the columns a_j = a[:, j]) and PSD-projected 9x9
    Hessian (column-major DOF order 3 j + i) of kappa_v |A^T A - I|^2."""
    g_mat = a.T @ a - np.eye(3)
    e = kappa_v * float((g_mat * g_mat).sum())
    if not derivatives:
        return e
    grad = 4 * kappa_v * a @ g_mat            # column k: 4 kV sum_j G_kj a_j
    aat = a @ a.T
    h = np.zeros((9, 9))
    for k in range(3):
        for l in range(3):
            blk = g_mat[k, l] * np.eye(3) + np.outer(a[:, l], a[:, k])
            if k == l:
                blk = blk + aat
            h[3 * k:3 * k + 3, 3 * l:3 * l + 3] = 4 * kappa_v * blk
    w, v = np.linalg.eigh(0.5 * (h + h.T))
    h = (v * np.maximum(w, 0)) @ v.T
    return e, grad, h
