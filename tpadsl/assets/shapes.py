"""Built-in shapes: the primitives and the generated meshes of the default grammar.

Every built-in shape is made with trimesh, is watertight, y-up, centred at the origin and fits
the unit cube ``[-0.5, 0.5]^3`` with its largest extent equal to 1 (dimensionless: the scene's
``binds.size`` scales it to metres, see :mod:`tpadsl.assets.normalize`).

Ids: ``"cube"``, ``"sphere"``, ``"cylinder"`` and ``"gen:torus"``, ``"gen:capsule"``,
``"gen:cone"``, ``"gen:icosphere"``, ``"gen:box_rounded"``. The project ships no third-party mesh.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import UnknownShapeError

GENERATOR_VERSION = 2  # bump when a generated shape changes: it invalidates cached artefacts


def _trimesh():
    import trimesh
    return trimesh


def _rotate_z_to_y(mesh):
    """trimesh builds cylinders, cones and capsules along +z; the scenes are y-up."""
    t = _trimesh()
    rot = t.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])
    mesh.apply_transform(rot)
    return mesh


def _cube():
    return _trimesh().creation.box(extents=(1.0, 1.0, 1.0))


def _sphere():
    return _trimesh().creation.icosphere(subdivisions=4, radius=0.5)


def _cylinder():
    return _rotate_z_to_y(_trimesh().creation.cylinder(radius=0.5, height=1.0, sections=64))


def _torus():
    # Lying flat (axis +y): major radius 0.35, tube radius 0.15 -> extents 1 x 0.3 x 1.
    m = _trimesh().creation.torus(major_radius=0.35, minor_radius=0.15, major_sections=64, minor_sections=32)
    return _rotate_z_to_y(m)


def _capsule():
    # Upright: radius 0.25, total height 1.
    return _rotate_z_to_y(_trimesh().creation.capsule(height=0.5, radius=0.25, count=[32, 32]))


def _cone():
    # Upright, apex at +y; trimesh's cone has its base at z=0: centre it afterwards.
    return _rotate_z_to_y(_trimesh().creation.cone(radius=0.5, height=1.0, sections=64))


def _icosphere():
    # A deliberately faceted sphere (80 faces), distinct from the smooth "sphere".
    return _trimesh().creation.icosphere(subdivisions=1, radius=0.5)


def _box_rounded(radius: float = 0.1, bands: int = 4, flat: int = 8):
    """A unit cube with edges and corners rounded at ``radius``: a cube whose face grids are dense
    only near the edges, projected onto the Minkowski sum of a smaller box and a sphere."""
    t = _trimesh()
    h = 0.5 - radius
    s = np.concatenate([np.linspace(-0.5, -h, bands + 1)[:-1], np.linspace(-h, h, flat + 1)[:-1],
                        np.linspace(h, 0.5, bands + 1)])
    n = len(s)
    u, w = np.meshgrid(s, s, indexing="ij")
    quad = np.array([[i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1]
                     for i in range(n - 1) for j in range(n - 1)])
    tris = np.concatenate([quad[:, [0, 1, 2]], quad[:, [0, 2, 3]]])
    verts, faces = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.empty((n * n, 3))
            p[:, axis] = 0.5 * sign
            p[:, (axis + 1) % 3] = u.reshape(-1)
            p[:, (axis + 2) % 3] = w.reshape(-1)
            f = tris if sign > 0 else tris[:, ::-1]
            faces.append(f + sum(len(v) for v in verts))
            verts.append(p)
    v = np.concatenate(verts)
    q = np.clip(v, -h, h)
    d = v - q
    v = q + radius * d / np.linalg.norm(d, axis=1, keepdims=True)
    m = t.Trimesh(v, np.concatenate(faces), process=True)
    m.merge_vertices()
    m.fix_normals()
    return m


BUILTIN: dict[str, Callable] = {
    "cube": _cube,
    "sphere": _sphere,
    "cylinder": _cylinder,
    "gen:torus": _torus,
    "gen:capsule": _capsule,
    "gen:cone": _cone,
    "gen:icosphere": _icosphere,
    "gen:box_rounded": _box_rounded,
}


def builtin_ids() -> list[str]:
    """The ids of every built-in shape, primitives first."""
    return list(BUILTIN)


def generate(shape_id: str):
    """The built-in shape ``shape_id`` as a watertight ``trimesh.Trimesh`` in the unit cube."""
    make = BUILTIN.get(shape_id)
    if make is None:
        from ..errors import did_you_mean
        raise UnknownShapeError(f"unknown built-in shape '{shape_id}'",
                                hint=did_you_mean(shape_id, BUILTIN) or f"built-ins: {', '.join(BUILTIN)}")
    mesh = make()
    lo, hi = mesh.bounds
    mesh.apply_translation(-(lo + hi) / 2)
    mesh.apply_scale(1.0 / float(np.max(hi - lo)))
    mesh.fix_normals()
    return mesh
