"""The entry points simulators and renderers call: :func:`prepare_object`, :func:`prepare_scene`.

Each artefact is made from the shape's *canonical* mesh (see :mod:`.normalize`) and cached by
content hash (see :mod:`.cache`), then placed in the scene: world coordinates in metres, the
placed mesh's AABB centred at the object's ``binds.position`` and fitting its ``binds.size``.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import normalize, particles as _particles, sdf as _sdf, tetra
from .cache import ArtifactCache, artefact_key
from .errors import AssetError
from ..scene import Scene, SceneObject
from .library import Library, ShapeSource, mesh_hash

KINDS = ("surface", "tet", "particles", "sdf")


@dataclass(frozen=True, slots=True, kw_only=True)
class ObjectSpec:
    """What the asset pipeline needs of a scene object (sizes/positions [m], density [kg/m^3])."""

    id: str
    shape: str
    size: tuple[float, float, float]
    position: tuple[float, float, float]
    static: bool = False
    density: float | None = None
    size_label: str | None = None
    material: str | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class SurfaceMesh:
    """A placed triangle surface: ``vertices`` (n, 3) [m], ``faces`` (m, 3) int32, outward."""

    vertices: np.ndarray
    faces: np.ndarray

    def to_trimesh(self):
        import trimesh
        return trimesh.Trimesh(self.vertices, self.faces, process=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class Prepared:
    """A prepared artefact of one object, placed in world coordinates.

    ``artefact`` is a :class:`SurfaceMesh`, :class:`~.tetra.TetMesh`, :class:`~.particles.Particles`
    or :class:`~.sdf.SdfGrid`; its attributes are also reachable on the ``Prepared`` itself
    (``prep.vertices``, ``prep.positions``). ``cache_hit`` tells whether it came from the cache.
    """

    kind: str
    object_id: str | None
    shape_id: str
    placement: normalize.Placement
    artefact: Any
    cache_key: str | None = None
    cache_hit: bool = False
    info: dict = field(default_factory=dict)

    def __getattr__(self, name):
        return getattr(object.__getattribute__(self, "artefact"), name)


# ---- scene objects -----------------------------------------------------------------------------

def _tree_nodes(node, out):
    if isinstance(node, dict):
        if "attributes" in node and "id" in node:
            out[node["id"]] = node
        for c in node.get("children", ()):
            _tree_nodes(c, out)
    return out


def _feat(node, attr, name, part="value"):
    return ((node or {}).get("attributes", {}).get(attr, {}).get(name) or {}).get(part)


def scene_objects(scene) -> list[ObjectSpec]:
    """The :class:`ObjectSpec` of every object of a :class:`~tpadsl.scene.Scene` (or, until every
    caller has moved to Scene, a scene dict; shape from the parse tree)."""
    if isinstance(scene, Scene):
        return [_spec_of(o) for o in scene.objects]
    if not isinstance(scene, dict) or not isinstance(scene.get("objects"), list):
        raise AssetError("not a scene: expected a dict with an 'objects' list")
    nodes = _tree_nodes(scene.get("tree"), {})
    return [object_spec(o, scene=scene, _nodes=nodes) for o in scene["objects"]]


def _spec_of(o: SceneObject) -> ObjectSpec:
    if o.shape is None:
        raise AssetError(f"object {o.id}: no shape found (a Shape.shape feature or a 'shape' bind)")
    size = o.size
    return ObjectSpec(id=o.id, shape=str(o.shape), size=tuple(float(x) for x in size),
                      position=tuple(float(x) for x in o.position), static=o.static,
                      density=float(o.value("Physics.density")) if o.value("Physics.density") is not None else None,
                      size_label=o.bind_labels.get("size") or o.node.label("Shape.size"), material=o.material)


def object_spec(obj, *, scene=None, _nodes=None) -> ObjectSpec:
    """An :class:`ObjectSpec` from a :class:`~tpadsl.scene.SceneObject`, a scene's ``objects[]``
    entry (with ``scene``, a Scene or scene dict, for its parse-tree node), or a plain dict
    ``{"shape", "size", "position", ["id", "density", "static"]}``."""
    if isinstance(obj, ObjectSpec):
        return obj
    if isinstance(obj, SceneObject):
        return _spec_of(obj)
    if isinstance(scene, Scene):
        if isinstance(obj, dict) and obj.get("id") in {o.id for o in scene.objects}:
            return _spec_of(scene.object(obj["id"]))
        scene = scene.to_json()
    if not isinstance(obj, dict):
        raise AssetError(f"a scene object is a dict, got {type(obj).__name__}")
    binds = obj.get("binds", {})
    node = None
    if scene is not None:
        node = (_nodes if _nodes is not None else _tree_nodes(scene.get("tree"), {})).get(obj.get("id"))
    oid = obj.get("id")
    shape = obj.get("shape") or binds.get("shape") or _feat(node, "Shape", "shape")
    size = obj.get("size") or binds.get("size") or _feat(node, "Shape", "size")
    pos = obj.get("position") or binds.get("position") or _feat(node, "Motion", "initial_position")
    missing = [n for n, v in (("shape", shape), ("size", size), ("position", pos)) if v is None]
    if missing:
        hint = None if scene is not None or "binds" not in obj else "pass scene=... so the parse tree is read"
        raise AssetError(f"object {oid or '?'}: no {', '.join(missing)} found", hint=hint)
    if isinstance(size, (int, float)):
        size = [size] * 3
    density = obj.get("density") or _feat(node, "Physics", "density")
    return ObjectSpec(id=oid, shape=str(shape), size=tuple(float(s) for s in size),
                      position=tuple(float(p) for p in pos), static=bool(obj.get("static", False)),
                      density=float(density) if density is not None else None,
                      size_label=obj.get("size_label") or (obj.get("bind_labels") or {}).get("size")
                      or _feat(node, "Shape", "size", "label"),
                      material=binds.get("material") or obj.get("material"))


# ---- canonical meshes --------------------------------------------------------------------------

_CANON: "OrderedDict[tuple, tuple]" = OrderedDict()
_CANON_MAX = 64


def _memo_key(shape_id: str, library: Library):
    """Built-ins by id; files by id, real path, size and modification time (an edit reloads)."""
    if ":" not in shape_id or shape_id.startswith("gen:"):
        return (shape_id,)
    try:
        path = library.source_path(shape_id)
        st = os.stat(path) if path is not None else None
    except (OSError, ValueError):
        return None
    if st is None:
        return None
    roots = tuple(sorted({str(r) for r in library.roots} | {str(f.folder) for f in library.folders}))
    return (shape_id, os.path.realpath(path), st.st_size, st.st_mtime_ns, roots)


def canonical(shape_id: str, library: Library) -> tuple[ShapeSource, Any, str]:
    """``(source, canonical trimesh, canonical content hash)`` of a shape, memoised in-process
    (a mesh file is read once per process while it is unchanged)."""
    memo = _memo_key(shape_id, library)
    if memo is not None and memo in _CANON:
        _CANON.move_to_end(memo)
        return _CANON[memo]
    src = library.resolve(shape_id)
    can = normalize.canonicalize(src.mesh, up=src.up)
    out = (src, can, mesh_hash(can.vertices, can.faces))
    if memo is not None:
        _CANON[memo] = out
        while len(_CANON) > _CANON_MAX:
            _CANON.popitem(last=False)
    return out


def _default_library() -> Library:
    return Library.from_env()


def _meta(src: ShapeSource, chash: str, **extra) -> dict:
    return {"shape_id": src.shape_id, "origin": src.origin, "source_hash": src.content_hash,
            "canonical_hash": chash, **extra}


def _canonical_tet(src, can, chash, quality: tetra.TetQuality, cache: ArtifactCache):
    key = artefact_key("tet", mesh_hash=chash, params=quality.to_dict())
    before = cache.stats.hits

    def compute():
        tm = tetra.tetrahedralize(can.vertices, can.faces, quality, name=src.origin if src.origin != "generated"
                                  else src.shape_id)
        return tm.to_arrays(), _meta(src, chash, quality=quality.to_dict(), tets=len(tm.tets),
                                     volume_canonical=tm.volume())
    arrays, meta = cache.get_or_compute("tet", key, compute)
    tm = tetra.TetMesh(vertices=arrays["vertices"], tets=arrays["tets"], surface_faces=arrays["surface_faces"])
    return tm, key, cache.stats.hits > before, meta


def _canonical_sdf(src, can, chash, resolution, padding, method, cache):
    key = artefact_key("sdf", mesh_hash=chash, params={"resolution": resolution, "padding": padding})
    before = cache.stats.hits

    def compute():
        g = _sdf.compute(can.vertices, can.faces, resolution=resolution, padding=padding, method=method)
        return g.to_arrays(), _meta(src, chash, resolution=resolution, padding=padding, shape=list(g.shape))
    arrays, meta = cache.get_or_compute("sdf", key, compute)
    g = _sdf.SdfGrid(values=arrays["values"], origin=arrays["origin"], spacing=float(arrays["spacing"]))
    return g, key, cache.stats.hits > before, meta


def _canonical_particles(src, can, chash, spacing_c, method, cache):
    spacing_c = float(f"{spacing_c:.12g}")
    key = artefact_key("particles", mesh_hash=chash, params={"spacing": spacing_c})
    before = cache.stats.hits

    def compute():
        p = _particles.fill(can.vertices, can.faces, spacing=spacing_c, method=method,
                            name=src.origin if src.origin != "generated" else src.shape_id)
        return {"positions": p.positions}, _meta(src, chash, spacing=spacing_c, count=p.count)
    arrays, meta = cache.get_or_compute("particles", key, compute)
    return arrays["positions"], key, cache.stats.hits > before, meta


# ---- entry points ------------------------------------------------------------------------------

def prepare_object(obj, *, kind: str, scene=None, spacing: float | None = None,
                   density: float | None = None, quality=None, resolution: int = 64, padding: float = 0.1,
                   cache: ArtifactCache | None = None, library: Library | None = None,
                   method: str = "warp") -> Prepared:
    """Prepare one object's ``kind`` artefact ("surface", "tet", "particles" or "sdf"), placed.

    ``obj``: a :class:`~tpadsl.scene.SceneObject`, a scene ``objects[]`` entry (with ``scene``),
    an :class:`ObjectSpec` or a plain dict.
    ``spacing`` [m]: particle spacing (default: the largest placed extent / 32). ``density``
    [kg/m^3]: particle mass density (default: the object's ``Physics.density``, else 1000).
    ``quality``: a tet preset name or :class:`~.tetra.TetQuality` (default: the object's size
    label, else "Medium"). ``resolution``/``padding``: SDF grid nodes along the longest axis and
    margin fraction. ``cache``: an :class:`ArtifactCache` (default under ``cache_dir('assets')``).
    """
    if kind not in KINDS:
        raise AssetError(f"unknown artefact kind '{kind}' (one of {', '.join(KINDS)})")
    spec = object_spec(obj, scene=scene)
    library = library or _default_library()
    cache = cache or ArtifactCache()
    src, can, chash = canonical(spec.shape, library)
    place = normalize.placement(np.ptp(can.vertices, axis=0), size=spec.size, position=spec.position)
    s, t = place.scale, np.asarray(place.position)
    common = {"object_id": spec.id, "shape_id": spec.shape, "placement": place}
    if kind == "surface":
        art = SurfaceMesh(vertices=place.apply(can.vertices), faces=np.asarray(can.faces, dtype=np.int32))
        return Prepared(kind=kind, artefact=art, info={"source_hash": src.content_hash}, **common)
    if kind == "tet":
        q = tetra.quality_for(quality if quality is not None else
                              (spec.size_label if spec.size_label in tetra.QUALITY else None))
        tm, key, hit, meta = _canonical_tet(src, can, chash, q, cache)
        return Prepared(kind=kind, artefact=tm.transformed(s, t), cache_key=key, cache_hit=hit, info=meta, **common)
    if kind == "sdf":
        g, key, hit, meta = _canonical_sdf(src, can, chash, int(resolution), float(padding), method, cache)
        return Prepared(kind=kind, artefact=g.transformed(s, t), cache_key=key, cache_hit=hit, info=meta, **common)
    if spacing is None:
        spacing = max(place.extents) / 32
    if not (isinstance(spacing, (int, float)) and math.isfinite(spacing) and spacing > 0):
        raise AssetError(f"object {spec.id}: particle spacing must be a positive number of metres, got {spacing!r}")
    rho = density if density is not None else (spec.density if spec.density is not None else 1000.0)
    pos_c, key, hit, meta = _canonical_particles(src, can, chash, spacing / s, method, cache)
    vol = np.full(len(pos_c), float(spacing) ** 3)
    art = _particles.Particles(positions=place.apply(pos_c), volumes=vol, masses=vol * rho,
                               spacing=float(spacing), density=float(rho))
    return Prepared(kind=kind, artefact=art, cache_key=key, cache_hit=hit, info=meta, **common)


def default_kinds(spec: ObjectSpec, simulator: str | None) -> tuple[str, ...]:
    """What a simulator family needs of an object, plus the surface for rendering: IPC takes
    tet meshes of dynamic objects; MPM takes particles of dynamic objects and SDFs of static ones."""
    if simulator == "ipc":
        return ("surface",) if spec.static else ("surface", "tet")
    if simulator == "mpm":
        return ("surface", "sdf") if spec.static else ("surface", "particles")
    return ("surface",)


def prepare_scene(scene, *, kinds=None, **options) -> dict[str, dict[str, Prepared]]:
    """Prepare every object of a :class:`~tpadsl.scene.Scene` (or scene dict):
    ``{object_id: {kind: Prepared}}``.

    ``kinds``: a sequence applied to every object, or None for :func:`default_kinds` of the
    scene's ``simulator``. Other keyword arguments go to :func:`prepare_object`.
    """
    options.setdefault("library", _default_library())
    options.setdefault("cache", ArtifactCache())
    out: dict[str, dict[str, Prepared]] = {}
    for spec in scene_objects(scene):
        family = scene.simulator if isinstance(scene, Scene) else scene.get("simulator")
        ks = tuple(kinds) if kinds is not None else default_kinds(spec, family)
        out[spec.id] = {k: prepare_object(spec, kind=k, **options) for k in ks}
    return out
