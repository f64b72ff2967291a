"""Analytic IPC set-ups and the independent step checker used by tests/test_ipc_*.py.

:class:`IpctkChecker` checks a solver after every step with IPC Toolkit (ipctk, the oracle):
the contact surface has no intersection, the step from the previous positions was collision
free, every tet keeps a positive volume, and every vertex stays inside the walls.
"""

from __future__ import annotations

import numpy as np
import pytest

from tpadsl_warp_ipc.contacts import Walls
from tpadsl_warp_ipc.meshes import box_surface, box_tets
from tpadsl_warp_ipc.solver import IpcSolver, Options
from tpadsl_warp_ipc.system import AFFINE, ELASTIC, STATIC, Body, build_system

G = 9.81
DHAT = 2e-3


def floor(mu=0.0, condition="separate"):
    return Walls(normals=np.array([[0.0, 1.0, 0.0]]), offsets=np.array([0.0]), friction=mu,
                 condition=condition)


def block(lo, hi, n=2, *, kind=AFFINE, e=1e9, nu=0.3, rho=1000.0, v=(0, 0, 0), mu=0.5, bid=None):
    x, t, f = box_tets(lo, hi, n)
    return Body(id=bid or f"b{np.round(lo, 3).tolist()}", kind=kind, vertices=x, faces=f, tets=t,
                youngs=e, poisson=nu, density=rho, velocity=np.asarray(v, float), friction=mu)


def obstacle(lo, hi, mu=0.5, bid="wall"):
    x, f = box_surface(lo, hi)
    return Body(id=bid, kind=STATIC, vertices=x, faces=f, friction=mu)


def solver(bodies, *, dt=1 / 24, accel=(0, -G, 0), walls=None, dhat=DHAT, scale=1.0, **opt):
    s = build_system(bodies, gravity=accel)
    return IpcSolver(s, dt=dt, accel=accel, dhat=dhat, walls=walls, scale=scale,
                     options=Options(**opt))


class IpctkChecker:
    """Runs steps and checks each with ipctk; records stats and surface positions."""

    def __init__(self, sol: IpcSolver):
        ipctk = pytest.importorskip("ipctk")
        self.ipctk, self.sol = ipctk, sol
        s = sol.s
        self.mesh = ipctk.CollisionMesh(np.asfortranarray(s.rest_x), np.asfortranarray(s.edges),
                                        np.asfortranarray(s.faces))
        self.x = s.surface_x(sol.q)
        self.stats, self.history = [], [self.x]

    def step(self, n=1):
        for _ in range(n):
            st = self.sol.step()
            x = self.sol.s.surface_x(self.sol.q)
            k = len(self.stats)
            assert not self.ipctk.has_intersections(self.mesh, np.asfortranarray(x)), f"step {k}"
            assert self.ipctk.is_step_collision_free(self.mesh, np.asfortranarray(self.x),
                                                     np.asfortranarray(x)), f"step {k}"
            assert st.min_distance > 0, f"step {k}"
            s = self.sol.s
            if len(s.tets):
                a = self.sol.q[s.tets]
                vol = np.einsum("ni,ni->n", np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]),
                                a[:, 3] - a[:, 0])
                assert (vol > 0).all(), f"step {k}: inverted tet"
            if self.sol.walls is not None:
                assert (self.sol.walls.distances(x[self.sol.dyn]) > 0).all(), f"step {k}"
            self.x = x
            self.stats.append(st)
            self.history.append(x)
        return self

    def body_x(self, b: int, x=None):
        idx = self.sol.s.body_surface[b][0]
        return (self.x if x is None else x)[idx]
