"""Writing solver state into the shared simulation-result format.

Per dynamic object ``<id>``: particles ``<id>`` (positions, velocities) every frame, and a
surface mesh ``<id>_surface``: varying topology (marching cubes each frame) for fluids,
granular media, snow, mud and fracturing solids; constant topology for elastic and rigid
solids (the rest-shape mesh carried by the particles: skinned with each nearest particle's
deformation gradient, or moved with the body's rigid transform). Colliders are static meshes
``<id>``.
"""

from __future__ import annotations

import numpy as np

from .materials import MaterialKind
from .scene import is_surface
from .surface import SurfaceExtractor, sdf_mesh, splash_surface


class FrameWriter:
    """Declares objects on a SimResultWriter and writes one frame at a time."""

    def __init__(self, writer, solver, setup, dyn, *, surfaces: bool = True,
                 velocities: bool = True, rest_surfaces: dict | None = None):
        from scipy.spatial import cKDTree

        from .particles import sdf_kind

        self.w, self.s, self.dyn = writer, solver, dyn
        self.ids = [o.id for o in dyn]
        self.velocities = velocities
        self.surfaces = surfaces
        self.extractor = SurfaceExtractor(solver, h=solver.dx / 2)
        self.spacing = float(np.median(solver.vol.numpy())) ** (1.0 / 3.0) if solver.n else solver.dx / 2
        taken = {o.id for o in setup.objects}
        meshes = {c.id: c.mesh for c in solver.colliders if c.mesh is not None}
        for o in setup.objects:
            if o.collider:
                if o.id in meshes:
                    v, f = meshes[o.id]
                else:
                    v, f = sdf_mesh(sdf_kind(o.shape), o.center, 0.5 * o.size, solver.dx / 4)
                writer.add_mesh(o.id, faces=f, vertices=v, static=True)
        x0 = solver.positions()
        owner = solver.owner_np
        self.owner = owner
        self.skins: dict[str, tuple] = {}
        for k, o in enumerate(dyn):
            writer.add_particles(o.id, velocities=velocities)
            if not surfaces:
                continue
            sid = f"{o.id}_surface"
            if sid in taken:
                raise ValueError(f"surface id {sid!r} clashes with an object id")
            if is_surface(o.material):
                writer.add_mesh(sid)
            else:
                if rest_surfaces and o.id in rest_surfaces:
                    v, f = rest_surfaces[o.id]
                else:
                    v, f = sdf_mesh(sdf_kind(o.shape), o.center, 0.5 * o.size, solver.dx / 2)
                writer.add_mesh(sid, faces=f)
                idx = np.nonzero(owner == k)[0]
                xs = x0[idx].astype(np.float64)
                _, near = cKDTree(xs).query(v.astype(np.float64))
                body = -1
                if solver.n_bodies and o.material.kind is MaterialKind.RIGID:
                    body = int(np.count_nonzero([d.material.kind is MaterialKind.RIGID
                                                 for d in dyn[:k]]))
                com0 = (xs * solver.mass_np[idx, None]).sum(0) / solver.mass_np[idx].sum()
                self.skins[sid] = (k, idx, near, v.astype(np.float64) - xs[near], body,
                                   v.astype(np.float64) - com0)

    def write(self, frame: int) -> None:
        s = self.s
        x = s.positions()
        v = s.velocities() if self.velocities else None
        pos = {oid: x[self.owner == k] for k, oid in enumerate(self.ids)}
        vel = {oid: v[self.owner == k] for k, oid in enumerate(self.ids)} if v is not None else None
        verts, faces = {}, {}
        if self.surfaces:
            F = s.deformation() if any(b < 0 for (_, _, _, _, b, _) in self.skins.values()) else None
            R = s.rigid_rotations() if s.n_bodies else None
            for k, o in enumerate(self.dyn):
                sid = f"{o.id}_surface"
                if sid in self.skins:
                    _, idx, near, off, body, off_com = self.skins[sid]
                    if body >= 0:
                        m = s.mass_np[idx]
                        com = (x[idx].astype(np.float64) * m[:, None]).sum(0) / m.sum()
                        verts[sid] = com + off_com @ R[body].T.astype(np.float64)
                    else:
                        p = idx[near]
                        verts[sid] = x[p] + np.einsum("nij,nj->ni", F[p], off)
                else:
                    mesh = None
                    if o.material.kind in (MaterialKind.FLUID, MaterialKind.MUD):
                        mesh = splash_surface(pos[o.id], self.spacing,
                                              clamp=(s.walls.lo, s.walls.hi))
                    vv, ff = mesh or self.extractor.extract(k, pos[o.id])
                    verts[sid], faces[sid] = vv, ff
        self.w.write_frame(positions=pos, velocities=vel, vertices=verts, faces=faces)
