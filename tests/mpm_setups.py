"""Analytic MPM set-ups shared by the tests/test_mpm_*.py files and bench/mpm_bench.py."""

from __future__ import annotations

import numpy as np


def make_solver(*, materials, dx, lo, hi, walls=(True,) * 6, condition="slip", friction=0.0,
                accel=(0.0, -9.81, 0.0), device="cpu", **kw):
    """A solver whose walls are the box ``lo``..``hi`` [m] (walls flagged in ``walls``)."""
    from tpadsl_warp_mpm.solver import MpmSolver, Walls

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pad = 3
    origin = lo - pad * dx
    shape = tuple(int(s) for s in np.ceil((hi - lo) / dx).astype(int) + 2 * pad + 1)
    return MpmSolver(device=device, dx=dx, origin=origin, shape=shape, materials=materials,
                     walls=Walls(lo=tuple(lo), hi=tuple(hi), active=tuple(walls),
                                 condition=condition, friction=friction),
                     accel=accel, **kw)


def block(lo, hi, h, *, material=0, owner=0, velocity=(0.0, 0.0, 0.0), body=-1):
    from tpadsl_warp_mpm.particles import fill_box
    from tpadsl_warp_mpm.solver import ParticleBlock

    x, vol = fill_box(lo, hi, h)
    return ParticleBlock(positions=x, velocity=np.asarray(velocity, float), volume=vol,
                         material=material, owner=owner, body=body)
