"""Shape library, normalisation, mesh folders, Thingi10K and bad-mesh errors."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from test_assets_common import (MESHES, THINGI_META, file_shape, need_meshes, obj, shared_cache,
                                shared_library)
from tpadsl.assets import (AssetError, Library, MeshDegenerateError, MeshFolder, MeshLoadError, MeshPathError,
                           Thingi10K, UnknownShapeError, builtin_ids, placement, prepare_object, prepare_scene,
                           scene_objects)
from tpadsl.errors import TpaError

GRAMMAR_SHAPES = ["cube", "sphere", "cylinder", "gen:torus", "gen:capsule", "gen:cone", "gen:icosphere",
                  "gen:box_rounded"]


def test_builtins_cover_the_default_grammar():
    from tpadsl.assets.cli import grammar_shapes
    from tpadsl.compiler import compile_file
    prog = compile_file(Path(__file__).resolve().parents[1] / "grammar" / "tpa_net.tpa")
    assert set(grammar_shapes(prog)) <= set(builtin_ids())
    assert builtin_ids() == GRAMMAR_SHAPES


@pytest.mark.parametrize("sid", GRAMMAR_SHAPES)
def test_builtin_shape_is_closed_unit_and_centred(sid):
    from tpadsl.assets.shapes import generate
    m = generate(sid)
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    lo, hi = m.bounds
    assert np.allclose((lo + hi) / 2, 0, atol=1e-9)
    assert math.isclose(float(np.max(hi - lo)), 1.0, rel_tol=1e-9)


def test_builtin_volumes_match_geometry():
    from tpadsl.assets.shapes import generate
    # analytic volumes of the solids the tessellations approximate (unit box)
    expect = {"cube": 1.0, "sphere": math.pi / 6, "cylinder": math.pi / 4, "gen:cone": math.pi / 12,
              "gen:torus": 2 * math.pi ** 2 * (0.35 / 1.0) * 0.15 ** 2,
              "gen:capsule": math.pi * 0.25 ** 2 * 0.5 + 4 / 3 * math.pi * 0.25 ** 3}
    r = 0.1
    expect["gen:box_rounded"] = ((1 - 2 * r) ** 3 + 6 * (1 - 2 * r) ** 2 * r + 3 * (1 - 2 * r) * math.pi * r ** 2
                                 + 4 / 3 * math.pi * r ** 3)
    for sid, v in expect.items():
        assert generate(sid).volume == pytest.approx(v, rel=0.02), sid


def test_placement_fits_box_and_centres():
    p = placement([1.0, 0.3, 1.0], size=[0.4, 0.4, 0.4], position=[1.0, 0.2, -0.5])
    assert p.scale == pytest.approx(0.4)
    assert p.extents == pytest.approx((0.4, 0.12, 0.4))
    assert p.bottom == pytest.approx(0.2 - 0.06)
    p = placement([0.5, 1.0, 0.5], size=[0.2, 0.6, 0.2], position=[0, 0, 0])   # limited by x, not y
    assert p.scale == pytest.approx(0.4) and p.extents == pytest.approx((0.2, 0.4, 0.2))
    with pytest.raises(AssetError):
        placement([1, 1, 1], size=[0.1, -1, 0.1], position=[0, 0, 0])


@pytest.mark.parametrize("sid", ["gen:torus", "gen:capsule", "cube"])
def test_surface_agrees_with_scene_box(sid):
    o = obj(sid, size=0.37, position=(0.2, 0.185, -0.3))
    s = prepare_object(o, kind="surface", cache=shared_cache(), library=shared_library())
    lo, hi = s.vertices.min(axis=0), s.vertices.max(axis=0)
    assert np.allclose((lo + hi) / 2, o["position"], atol=1e-9)          # AABB centre = binds.position
    assert np.allclose(hi - lo, s.placement.extents, atol=1e-9)          # actual extents exposed
    assert np.max(hi - lo) == pytest.approx(0.37) and np.all(hi - lo <= 0.37 + 1e-9)
    assert s.to_trimesh().is_watertight


def test_prepare_scene_reads_shapes_from_the_parse_tree():
    from tpadsl.compiler import compile_file
    from tpadsl.sampler import Sampler
    prog = compile_file(Path(__file__).resolve().parents[1] / "grammar" / "tpa_net.tpa")
    scene = Sampler(prog).sample(seed=3, index=1)
    specs = scene_objects(scene)
    assert [s.id for s in specs] == [o["id"] for o in scene["objects"]]
    out = prepare_scene(scene, kinds=["surface"], cache=shared_cache(), library=shared_library())
    for o in scene["objects"]:
        s = out[o["id"]]["surface"]
        lo, hi = s.vertices.min(axis=0), s.vertices.max(axis=0)
        assert np.allclose((lo + hi) / 2, o["binds"]["position"], atol=1e-9)
        assert np.all(hi - lo <= np.asarray(o["binds"]["size"]) + 1e-9)
        assert np.max((hi - lo) / np.asarray(o["binds"]["size"])) == pytest.approx(1.0)
    with pytest.raises(AssetError, match="no shape"):
        prepare_object(scene["objects"][0], kind="surface", cache=shared_cache())   # no scene: no parse tree


def test_shared_meshes_load_and_normalise():
    need_meshes()
    lib = shared_library()
    for name in ["cow.obj", "spot.obj", "beetle.obj", "teapot.obj", "__tracked_surface.stl"]:
        s = prepare_object(obj(file_shape(name), size=0.5, position=(0, 0.25, 0)), kind="surface",
                           cache=shared_cache(), library=lib)
        ext = s.vertices.max(axis=0) - s.vertices.min(axis=0)
        assert np.max(ext) == pytest.approx(0.5), name
    assert lib.resolve(file_shape("spot.obj")).mesh.is_watertight   # UV seams merged


# ---- mesh folders ----------------------------------------------------------------------------

def _write_folder(tmp_path, meshes, files):
    import trimesh
    from tpadsl.assets.shapes import generate
    for fname, sid in files.items():
        generate(sid).export(tmp_path / fname)
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "tpadsl.meshes", "version": 1, "meshes": meshes}))
    return tmp_path


def test_mesh_folder_with_manifest(tmp_path):
    _write_folder(tmp_path, [
        {"id": "duck", "file": "duck.ply", "nouns": ["duck", "rubber duck"], "tags": ["toy"], "licence": "CC0",
         "source": "test"},
        {"id": "rocket", "file": "rocket.stl", "up": "z", "licence": "CC-BY-4.0"}],
        {"duck.ply": "gen:capsule", "rocket.stl": "gen:cone"})
    lib = Library(folders=[tmp_path])
    ids = [e.shape_id for e in lib.entries()]
    assert "mesh:duck" in ids and "mesh:rocket" in ids and "cube" in ids
    duck = lib.resolve("mesh:duck")
    assert duck.nouns == ("duck", "rubber duck") and duck.licence == "CC0"
    # "up": "z": the file's +z becomes +y, its +y becomes -z: the cone (apex along the file's +y, centre
    # of mass a quarter of the height above the base) points along -z with its centroid at z = +1/4
    s = prepare_object({"shape": "mesh:rocket", "size": [1, 1, 1], "position": [0, 0, 0]}, kind="surface",
                       cache=shared_cache(), library=lib)
    assert s.to_trimesh().center_mass == pytest.approx([0, 0, 0.25], abs=0.01)
    with pytest.raises(UnknownShapeError, match="did you mean 'mesh:duck'"):
        lib.resolve("mesh:duk")


def test_mesh_folder_without_manifest(tmp_path):
    from tpadsl.assets.shapes import generate
    generate("gen:torus").export(tmp_path / "ring.obj")
    assert [e.shape_id for e in MeshFolder(tmp_path).entries()] == ["mesh:ring"]


def test_manifest_path_outside_folder_is_refused(tmp_path):
    need_meshes()
    inner = tmp_path / "lib"
    inner.mkdir()
    (inner / "link.obj").symlink_to(MESHES / "cow.obj")      # a link pointing out of the folder
    (inner / "manifest.json").write_text(json.dumps({"meshes": [
        {"id": "up", "file": "../outside.obj"}, {"id": "link", "file": "link.obj"}]}))
    (tmp_path / "outside.obj").write_text("v 0 0 0\n")
    lib = Library(folders=[inner])
    for sid in ("mesh:up", "mesh:link"):
        with pytest.raises(MeshPathError, match="outside the declared mesh roots"):
            lib.resolve(sid)
    with pytest.raises(MeshPathError, match="cow.obj"):
        Library(roots=[tmp_path]).resolve(file_shape("cow.obj"))


def test_bad_manifest(tmp_path):
    (tmp_path / "manifest.json").write_text('{"meshes": [{"id": "a"}]}')
    with pytest.raises(AssetError, match="manifest.json"):
        MeshFolder(tmp_path)
    (tmp_path / "manifest.json").write_text('{"meshes": [')
    with pytest.raises(AssetError, match=r"manifest.json:1:\d+: invalid JSON"):
        MeshFolder(tmp_path)


# ---- bad meshes ------------------------------------------------------------------------------

def _artefact_files(root: Path):
    return [p for p in root.rglob("*") if p.is_file() and ".locks" not in p.parts]


@pytest.mark.parametrize("content,fname,err", [
    (b"", "empty.obj", MeshDegenerateError),
    (b"# only a comment\n", "nothing.obj", MeshDegenerateError),
    (b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "degenerate.obj", MeshDegenerateError),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n", "flat.obj", MeshDegenerateError),
    (b"solid x\n facet normal 0 0 1\n garbage here\nendsolid\n\x00\x01", "broken.stl", (MeshLoadError, MeshDegenerateError)),
    (b"\x89PNG\r\n", "image.png", MeshLoadError),
])
def test_bad_mesh_errors_name_the_file_and_leave_nothing(tmp_path, content, fname, err):
    from tpadsl.assets import ArtifactCache
    mesh_dir = tmp_path / "m"
    mesh_dir.mkdir()
    (mesh_dir / fname).write_bytes(content)
    cache = ArtifactCache(tmp_path / "cache")
    lib = Library(roots=[mesh_dir])
    for kind in ("surface", "tet", "particles", "sdf"):
        with pytest.raises(err) as info:
            prepare_object(obj(f"file:{mesh_dir / fname}"), kind=kind, cache=cache, library=lib)
        assert fname in str(info.value) and isinstance(info.value, TpaError)
    assert _artefact_files(tmp_path / "cache") == []


def test_missing_file_and_unknown_shape(tmp_path):
    lib = Library(roots=[tmp_path])
    with pytest.raises(MeshPathError, match="nope.obj: mesh file not found"):
        lib.resolve(f"file:{tmp_path / 'nope.obj'}")
    with pytest.raises(UnknownShapeError, match="did you mean 'sphere'"):
        lib.resolve("spere")
    with pytest.raises(UnknownShapeError, match="did you mean 'gen:torus'"):
        lib.resolve("gen:toru")


def test_flat_shared_mesh_is_degenerate():
    need_meshes()
    with pytest.raises(MeshDegenerateError, match="woody.obj: mesh is degenerate"):
        shared_library().resolve(file_shape("woody.obj"))


# ---- Thingi10K -------------------------------------------------------------------------------

def _thingi_cache(tmp_path):
    """A thingi10k package cache laid out as ``thingi10k.init(cache_dir=...)`` leaves it."""
    from tpadsl.assets.shapes import generate
    cache = tmp_path / "thingi"
    npz = cache / "thingi10k_npz_extracted" / "npz"
    raw = cache / "thingi10k_raw_extracted" / "Thingi10K" / "raw_meshes"
    npz.mkdir(parents=True)
    raw.mkdir(parents=True)
    (cache / "thingi10k_npz_extracted" / ".complete").write_text("test")
    cone = generate("gen:cone")                     # apex along +y; stored z-up as Thingi10K is
    v = cone.vertices[:, [0, 2, 1]] * [1, -1, 1]    # file z = canonical y
    np.savez(npz / "32770.npz", vertices=v * 40.0, facets=cone.faces.astype(np.int32))
    generate("gen:torus").export(raw / "34783.stl")
    return cache


def test_thingi10k_local_cache(tmp_path):
    cache = _thingi_cache(tmp_path)
    meta = THINGI_META if THINGI_META.is_dir() else None
    th = Thingi10K(cache, metadata_dir=meta)
    assert th.available()
    entries = {e.shape_id: e for e in th.entries()}
    assert set(entries) == {"thingi10k:32770", "thingi10k:34783"}
    if meta is not None:
        assert entries["thingi10k:32770"].licence.startswith("Creative Commons")
        assert "Octocat" in entries["thingi10k:32770"].nouns[0] and "cat" in entries["thingi10k:32770"].tags
    lib = Library(thingi10k=th)
    s = prepare_object(obj("thingi10k:32770", size=1.0, position=(0, 0, 0)), kind="surface", cache=shared_cache(),
                       library=lib)
    apex = s.vertices[np.argmax(s.vertices[:, 1])]
    assert apex[1] == pytest.approx(0.5) and np.hypot(apex[0], apex[2]) < 1e-6   # z-up file turned y-up
    torus = lib.resolve("thingi10k:34783")                                       # raw STL through lagrange
    assert torus.mesh.is_watertight
    with pytest.raises(UnknownShapeError, match="not in the local cache"):
        lib.resolve("thingi10k:99")
    with pytest.raises(UnknownShapeError, match="with a number"):
        lib.resolve("thingi10k:abc")


def test_library_from_env(tmp_path, monkeypatch):
    _write_folder(tmp_path / "f" if (tmp_path / "f").mkdir() is None else None, [{"id": "t", "file": "t.obj"}],
                  {"t.obj": "gen:torus"})
    monkeypatch.setenv("TPADSL_MESH_PATH", str(tmp_path / "f"))
    monkeypatch.setenv("TPADSL_THINGI10K_CACHE", str(_thingi_cache(tmp_path)))
    ids = [e.shape_id for e in Library.from_env().entries()]
    assert "mesh:t" in ids and "thingi10k:32770" in ids
