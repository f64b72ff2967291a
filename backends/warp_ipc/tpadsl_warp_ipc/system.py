"""The discrete system: bodies -> one DOF vector, mass matrix, contact surface and its map.

DOFs are 3-vector *nodes*: the vertices of every elastic tet mesh, then four nodes per affine
(rigid) body. The contact surface is every body's boundary triangles (elastic, affine and
static obstacles); its vertices are x_s = J q + x_const with J a sparse scalar matrix
(ns x nn): weight 1 for an elastic vertex, the affine weights (1, xbar) for an affine body's
vertex, and none for a static vertex (whose position is x_const).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import abd
from .elastic import lame, rest_data

ELASTIC, AFFINE, STATIC = 0, 1, 2


@dataclass(slots=True, kw_only=True)
class Body:
    """One object. ``kind`` ELASTIC / AFFINE (tets needed) or STATIC (surface only).

    ``vertices`` [m] (tet mesh vertices, or the surface's for STATIC), ``tets`` (m, 4),
    ``faces`` (k, 3) outward surface triangles indexing ``vertices``; ``youngs`` [Pa],
    ``poisson``, ``density`` [kg/m^3], ``velocity`` [m/s], ``friction`` [1].
    """

    id: str
    kind: int
    vertices: np.ndarray
    faces: np.ndarray
    tets: np.ndarray | None = None
    youngs: float = 1e5
    poisson: float = 0.3
    density: float = 1000.0
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    friction: float = 0.5
    pinned: np.ndarray | None = None   # (n,) bool: elastic vertices held at their rest place


@dataclass(slots=True)
class System:
    """Everything the solver needs, SI units. Built by :func:`build_system`."""

    bodies: list
    q0: np.ndarray               # (nn, 3) initial node values
    v0: np.ndarray               # (nn, 3) initial node velocities
    mass: sp.csr_matrix          # (3nn, 3nn)
    node_mass: np.ndarray        # (nn,) diagonal-ish mass per node for scaling [kg]
    gravity_force: np.ndarray    # (nn, 3) generalized force of unit acceleration (times g)
    J: sp.csr_matrix             # (ns, nn)
    x_const: np.ndarray          # (ns, 3)
    surf_body: np.ndarray        # (ns,) body index of each surface vertex
    faces: np.ndarray            # (nf, 3) surface triangles (surface vertex indices)
    edges: np.ndarray            # (ne, 2)
    rest_x: np.ndarray           # (ns, 3) rest surface positions
    tets: np.ndarray             # (nt, 4) elastic tets (node indices)
    tet_binv: np.ndarray
    tet_vol: np.ndarray
    tet_g: np.ndarray
    tet_mu: np.ndarray
    tet_lam: np.ndarray
    affine: list                 # per affine body: dict(nodes, kappa_v, mass, ...)
    body_surface: list           # per body: (surface vertex indices, local faces)
    body_kind: np.ndarray
    body_friction: np.ndarray
    elastic_nodes: np.ndarray    # node indices of elastic vertices
    fixed: np.ndarray            # (nn,) bool: nodes held fixed (Dirichlet)
    _groups_cache: list | None = None

    @property
    def n_nodes(self) -> int:
        return len(self.q0)

    def surface_x(self, q: np.ndarray) -> np.ndarray:
        return self.J @ q + self.x_const


def _edges(faces: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1)
    return np.unique(e, axis=0)


def build_system(bodies: list[Body], *, gravity) -> System:
    """Lay out nodes, masses and the contact surface of ``bodies``; ``gravity`` [m/s^2]."""
    q, v, nm, rows, cols, vals = [], [], [], [], [], []
    mrows, mcols, mvals = [], [], []
    jr, jc, jv, xc, sbody, faces, rest = [], [], [], [], [], [], []
    tets, mus, lams, binvs, vols, gs, affine, body_surface, el_nodes = [], [], [], [], [], [], [], [], []
    fixed = []
    grav = np.asarray(gravity, float)
    gforce = []
    nn = ns = 0
    for bi, b in enumerate(bodies):
        surf = np.unique(b.faces)
        loc = np.full(len(b.vertices), -1)
        loc[surf] = np.arange(len(surf))
        sidx = ns + np.arange(len(surf))
        faces.append(loc[b.faces] + ns)
        body_surface.append((sidx, loc[b.faces].astype(np.int32)))
        sbody.append(np.full(len(surf), bi))
        rest.append(b.vertices[surf])
        if b.kind == ELASTIC:
            binv, vol, g = rest_data(b.vertices, b.tets)
            mu, lam = lame(b.youngs, b.poisson)
            m = np.zeros(len(b.vertices))
            np.add.at(m, b.tets.ravel(), np.repeat(b.density * vol / 4, 4))
            tets.append(b.tets + nn); binvs.append(binv); vols.append(vol); gs.append(g)
            mus.append(np.full(len(vol), mu)); lams.append(np.full(len(vol), lam))
            q.append(b.vertices); v.append(np.tile(b.velocity, (len(b.vertices), 1)))
            nm.append(m); gforce.append(m[:, None] * grav)
            mrows.append(nn + np.arange(len(m))); mcols.append(nn + np.arange(len(m))); mvals.append(m)
            jr.append(sidx); jc.append(nn + surf); jv.append(np.ones(len(surf)))
            xc.append(np.zeros((len(surf), 3)))
            el_nodes.append(nn + np.arange(len(m)))
            fixed.append(np.zeros(len(m), bool) if b.pinned is None else np.asarray(b.pinned, bool))
            nn += len(b.vertices)
        elif b.kind == AFFINE:
            mass, com, s2, vol = abd.mass_properties(b.vertices, b.tets, b.density)
            xbar = b.vertices[surf] - com
            w = abd.weights(xbar)
            m4 = np.zeros((4, 4))
            m4[0, 0], m4[1:, 1:] = mass, s2
            nodes = nn + np.arange(4)
            q.append(np.vstack([com, np.eye(3).T])); v.append(np.vstack([b.velocity, np.zeros((3, 3))]))
            nm.append(np.array([mass, s2[0, 0], s2[1, 1], s2[2, 2]]))
            gforce.append(np.vstack([mass * grav, np.zeros((3, 3))]))
            r, c = np.meshgrid(nodes, nodes, indexing="ij")
            mrows.append(r.ravel()); mcols.append(c.ravel()); mvals.append(m4.ravel())
            jr.append(np.repeat(sidx, 4)); jc.append(np.tile(nodes, len(surf))); jv.append(w.ravel())
            xc.append(np.zeros((len(surf), 3)))
            affine.append(dict(nodes=nodes, kappa_v=b.youngs * vol, mass=mass, body=bi))
            fixed.append(np.zeros(4, bool))
            nn += 4
        else:
            xc.append(b.vertices[surf])
        ns += len(surf)
    mrow, mcol, mval = (np.concatenate(a) if a else np.zeros(0) for a in (mrows, mcols, mvals))
    m3 = sp.coo_matrix((np.repeat(mval, 3), (3 * np.repeat(mrow, 3) + np.tile(np.arange(3), len(mrow)),
                                             3 * np.repeat(mcol, 3) + np.tile(np.arange(3), len(mrow)))),
                       shape=(3 * nn, 3 * nn)).tocsr()
    J = sp.coo_matrix((np.concatenate(jv), (np.concatenate(jr), np.concatenate(jc))),
                      shape=(ns, nn)).tocsr() if jv else sp.csr_matrix((ns, nn))
    allf = np.concatenate(faces).astype(np.int64)
    cat = lambda a, shape: np.concatenate(a) if a else np.zeros(shape)   # noqa: E731
    return System(
        bodies=bodies, q0=cat(q, (0, 3)), v0=cat(v, (0, 3)), mass=m3, node_mass=cat(nm, (0,)),
        gravity_force=cat(gforce, (0, 3)), J=J, x_const=cat(xc, (0, 3)),
        surf_body=cat(sbody, (0,)).astype(np.int64), faces=allf, edges=_edges(allf),
        rest_x=cat(rest, (0, 3)), tets=cat(tets, (0, 4)).astype(np.int64),
        tet_binv=cat(binvs, (0, 3, 3)), tet_vol=cat(vols, (0,)), tet_g=cat(gs, (0, 4, 3)),
        tet_mu=cat(mus, (0,)), tet_lam=cat(lams, (0,)), affine=affine, body_surface=body_surface,
        body_kind=np.array([b.kind for b in bodies]), body_friction=np.array([b.friction for b in bodies]),
        elastic_nodes=cat(el_nodes, (0,)).astype(np.int64), fixed=cat(fixed, (0,)).astype(bool))
