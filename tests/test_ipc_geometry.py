"""IPC building blocks against IPC Toolkit and against brute force (backends/warp_ipc)."""

from __future__ import annotations

import numpy as np
import pytest

from tpadsl_warp_ipc import barrier as B
from tpadsl_warp_ipc import distance as D
from tpadsl_warp_ipc import elastic as El
from tpadsl_warp_ipc.broadphase import box_pairs
from tpadsl_warp_ipc.ccd import accd

ipctk = pytest.importorskip("ipctk")


@pytest.mark.parametrize("kind", ["pt", "ee"])
def test_squared_distance_and_derivatives_match_ipctk(kind):
    rng = np.random.default_rng(0)
    x4 = rng.normal(size=(300, 4, 3))
    x4[:50, 1] = x4[:50, 0] + 1e-3 * rng.normal(size=(50, 3))   # near-degenerate pairs too
    cls = D.classify_pt if kind == "pt" else D.classify_ee
    d2, fam, perm = cls(x4)
    f, g, h = D.squared_distance(x4, fam, perm)
    name = "point_triangle" if kind == "pt" else "edge_edge"
    for i in range(len(x4)):
        a = [x4[i, j] for j in range(4)]
        rf = getattr(ipctk, f"{name}_distance")(*a)
        rg = getattr(ipctk, f"{name}_distance_gradient")(*a).ravel()
        rh = getattr(ipctk, f"{name}_distance_hessian")(*a)
        assert abs(rf - f[i]) <= 1e-10 * (1 + rf) and abs(rf - d2[i]) <= 1e-10 * (1 + rf)
        np.testing.assert_allclose(g[i], rg, atol=1e-8 * (1 + np.abs(rg).max()))
        np.testing.assert_allclose(h[i], rh, atol=1e-7 * (1 + np.abs(rh).max()))
    assert len(np.unique(fam)) >= 3


def test_barrier_matches_ipctk_and_pair_derivatives_match_finite_differences():
    bar = ipctk.ClampedLogBarrier()
    f = np.linspace(1e-6, 0.3, 50)
    ref = np.array([bar(x, 0.25) for x in f])
    np.testing.assert_allclose(B.barrier(f, 0.25)[0], ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(B.barrier(f, 0.25)[1], [bar.first_derivative(x, 0.25) for x in f],
                               rtol=1e-10, atol=1e-14)
    rng = np.random.default_rng(1)
    x4 = 0.3 * rng.normal(size=(200, 4, 3))
    ee = np.arange(200) % 2 == 1
    eps = 0.1 * np.ones(200) * 0.3 ** 4
    e, _, g, h = B.pair_energy(x4, ee, eps, 0.25)
    step = 1e-6
    for k in range(12):
        d = np.zeros((200, 12)); d[:, k] = step
        d = d.reshape(200, 4, 3)
        ep, _, gp, _ = B.pair_energy(x4 + d, ee, eps, 0.25)
        em, _, gm, _ = B.pair_energy(x4 - d, ee, eps, 0.25)
        np.testing.assert_allclose((ep - em) / (2 * step), g[:, k], atol=1e-5 * (1 + np.abs(g).max()))
        np.testing.assert_allclose((gp - gm) / (2 * step), h[:, :, k], atol=1e-4 * (1 + np.abs(h).max()))


def test_neo_hookean_analytic_eigensystem_projects_like_numeric_eigh():
    rng = np.random.default_rng(2)
    F = np.eye(3) + 0.4 * rng.normal(size=(40, 3, 3))
    mu, lam = np.full(40, 1.0), np.full(40, 4.0)
    vals, modes = El.eigensystem(F, mu, lam)
    Q = modes.reshape(40, 9, 9)
    exact = El.hessian_f_exact(F, mu, lam)
    np.testing.assert_allclose(np.einsum("nm,nmi,nmj->nij", vals, Q, Q), exact, atol=1e-9)
    w, v = np.linalg.eigh(exact)
    ref = np.einsum("nm,nim,njm->nij", np.maximum(w, 0), v, v)
    mine = np.einsum("nm,nmi,nmj->nij", np.maximum(vals, 0), Q, Q)
    np.testing.assert_allclose(mine, ref, atol=1e-9)
    assert (vals < 0).any()            # the test really exercises the projection


def test_accd_steps_keep_a_tenth_of_the_distance_and_catch_ipctk_collisions():
    """Along the returned step the exact distance (densely sampled) never drops below the
    10 % ACCD keeps; every pair that IPC Toolkit's Tight-Inclusion CCD finds colliding over
    the full step gets a step < 1, and pairs it finds free are mostly not held back."""
    rng = np.random.default_rng(3)
    n = 300
    x4 = rng.uniform(-1, 1, size=(n, 4, 3))
    p4 = rng.uniform(-2, 2, size=(n, 4, 3))
    ee = np.arange(n) % 2 == 0
    t = accd(x4, p4, ee)
    d0 = np.sqrt(np.where(ee, D.classify_ee(x4)[0], D.classify_pt(x4)[0]))
    for s in np.linspace(0, 1, 201):
        xs = x4 + (s * t)[:, None, None] * p4
        d = np.sqrt(np.where(ee, D.classify_ee(xs)[0], D.classify_pt(xs)[0]))
        assert (d >= 0.1 * d0 * (1 - 1e-9)).all()
    tight = ipctk.TightInclusionCCD()
    hits = 0
    for i in range(n):
        fn = tight.edge_edge_ccd if ee[i] else tight.point_triangle_ccd
        col, _ = fn(*x4[i], *(x4[i] + p4[i]))
        hits += col
        if col:
            assert t[i] < 1, f"pair {i}: ipctk finds a collision, ACCD allows the full step"
    assert hits > 5 and (t > 0).all()


def test_spatial_hash_finds_every_overlapping_pair():
    rng = np.random.default_rng(4)
    lo = rng.uniform(0, 1, size=(400, 3))
    hi = lo + rng.uniform(0, 0.08, size=(400, 3))
    lo2 = rng.uniform(0, 1, size=(300, 3))
    hi2 = lo2 + rng.uniform(0, 0.3, size=(300, 3)) ** 2
    got = {tuple(p) for p in box_pairs(lo, hi, lo2, hi2)}
    ov = ((lo[:, None] <= hi2[None]) & (lo2[None] <= hi[:, None])).all(2)
    assert got == {tuple(p) for p in np.argwhere(ov)}
    same = {tuple(p) for p in box_pairs(lo, hi, lo, hi, same=True)}
    ov = ((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None])).all(2)
    assert same == {(i, j) for i, j in np.argwhere(ov) if i < j}
