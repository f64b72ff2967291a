"""Tet meshes, particles and SDFs against the geometry they come from; the artefact cache."""

from __future__ import annotations

import json
import multiprocessing as mp
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from test_assets_common import OPEN, WATERTIGHT, cache_root, file_shape, need_meshes, obj, shared_cache, \
    shared_library
from tpadsl.assets import ArtifactCache, ftetwild_calls, prepare_object
from tpadsl.assets.particles import winding_numbers_numpy

GENERATED_TET = ["sphere", "gen:torus", "gen:cone"]


def _mesh_volume(o, lib):
    s = prepare_object(o, kind="surface", cache=shared_cache(), library=lib)
    m = s.to_trimesh()
    assert m.is_watertight
    return m.volume


def _tet(o, lib, cache=None):
    return prepare_object(o, kind="tet", quality="coarse", cache=cache or shared_cache(), library=lib)


@pytest.mark.parametrize("name", GENERATED_TET + WATERTIGHT)
def test_tet_volume_matches_watertight_mesh(name):
    if name.endswith((".obj", ".stl")):
        need_meshes()
        name = file_shape(name)
    lib = shared_library()
    o = obj(name, size=0.3, position=(0.1, 0.15, -0.2))
    tet = _tet(o, lib)
    vols = tet.tet_volumes()
    assert len(vols) > 100 and np.all(vols > 0)                          # every tet positive
    assert tet.volume() == pytest.approx(_mesh_volume(o, lib), rel=0.02)   # within 2 %
    # the extracted surface is closed (each directed edge meets its reverse: it may be non-manifold
    # where two tets touch along an edge), outward, and encloses the tet volume
    f = tet.surface_faces
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fwd = np.unique(e, axis=0, return_counts=True)
    back = np.unique(e[:, ::-1], axis=0, return_counts=True)
    assert np.array_equal(fwd[0], back[0]) and np.array_equal(fwd[1], back[1])
    tri = tet.vertices[f]
    enclosed = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    assert enclosed == pytest.approx(tet.volume(), rel=1e-9)
    # placed like the surface: AABB centred at the position, within the box
    lo, hi = tet.vertices.min(axis=0), tet.vertices.max(axis=0)
    assert np.allclose((lo + hi) / 2, o["position"], atol=0.01 * 0.3)
    assert np.max(hi - lo) == pytest.approx(0.3, rel=0.02)


def test_tet_of_sphere_against_analytic_volume():
    tet = _tet(obj("sphere", size=0.5), shared_library())
    assert tet.volume() == pytest.approx(4 / 3 * np.pi * 0.25 ** 3, rel=0.02)


@pytest.mark.parametrize("name", OPEN)
def test_tet_of_open_mesh(name):
    need_meshes()
    lib = shared_library()
    assert not lib.resolve(file_shape(name)).mesh.is_watertight
    tet = _tet(obj(file_shape(name)), lib)
    assert len(tet.tets) > 100 and np.all(tet.tet_volumes() > 0)
    ps = prepare_object(obj(file_shape(name)), kind="particles", spacing=0.006, cache=shared_cache(), library=lib)
    if name == "suzanne.obj":
        # nearly closed (eye sockets open): fTetWild's interior agrees with the winding-number one
        assert ps.total_volume() == pytest.approx(tet.volume(), rel=0.1)
    else:
        # a shell with a wide opening: "inside" is ill-defined; both find a comparable body
        assert 0.5 < ps.total_volume() / tet.volume() < 2


def test_second_prepare_is_a_cache_hit():
    lib = shared_library()
    o = obj("gen:capsule", size=0.25)
    first = _tet(o, lib)
    calls = ftetwild_calls()
    again = _tet(obj("gen:capsule", size=0.41, position=(1, 2, 3)), lib)            # another size: same tet
    fresh = _tet(o, lib, cache=ArtifactCache(cache_root()))                         # another cache object
    assert ftetwild_calls() == calls
    assert again.cache_hit and fresh.cache_hit and again.cache_key == first.cache_key
    assert np.array_equal(fresh.tets, first.tets) and np.allclose(fresh.vertices, first.vertices)
    assert again.volume() == pytest.approx(first.volume() * (0.41 / 0.25) ** 3)
    _tet(o, lib, cache=ArtifactCache(cache_root()))
    prepare_object(o, kind="tet", quality="Small", cache=shared_cache(), library=lib)  # other parameters: a miss
    assert ftetwild_calls() == calls + 1


def _prepare_in_worker(root):
    from tpadsl.assets import ArtifactCache, ftetwild_calls, prepare_object
    p = prepare_object({"shape": "gen:icosphere", "size": [0.2] * 3, "position": [0, 0, 0]}, kind="tet",
                       quality="coarse", cache=ArtifactCache(root))
    return ftetwild_calls(), len(p.tets)


def test_concurrent_workers_compute_once_and_never_corrupt(tmp_path):
    with mp.get_context("spawn").Pool(3) as pool:
        results = pool.map(_prepare_in_worker, [str(tmp_path)] * 3)
    assert sum(c for c, _ in results) == 1 and len({n for _, n in results}) == 1
    files = [p for p in tmp_path.rglob("*") if p.is_file() and ".locks" not in p.parts]
    assert len(files) == 1 and files[0].suffix == ".npz"


def test_failed_compute_leaves_nothing(tmp_path):
    cache = ArtifactCache(tmp_path)

    def boom():
        raise RuntimeError("tool crashed")
    with pytest.raises(RuntimeError):
        cache.get_or_compute("tet", "ab" * 32, boom)
    assert [p for p in tmp_path.rglob("*") if p.is_file() and ".locks" not in p.parts] == []
    # a truncated file (a disk that filled up) reads as a miss and is replaced
    arrays, meta = {"x": np.arange(3)}, {"m": 1}
    path = cache.put("tet", "cd" * 32, arrays, meta)
    path.write_bytes(path.read_bytes()[:20])
    assert cache.get("tet", "cd" * 32) is None
    got, _ = cache.get_or_compute("tet", "cd" * 32, lambda: (arrays, meta))
    assert np.array_equal(got["x"], np.arange(3)) and cache.get("tet", "cd" * 32) is not None


# ---- particles -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["sphere", "cube", "gen:torus", "gen:box_rounded"] + WATERTIGHT + ["fandisk.obj"])
def test_particle_volume_matches_mesh(name):
    if name.endswith(".obj"):
        need_meshes()
        name = file_shape(name)
    lib = shared_library()
    o = obj(name, size=0.3, density=700.0)
    ps = prepare_object(o, kind="particles", spacing=0.006, cache=shared_cache(), library=lib)
    vol = _mesh_volume(o, lib)
    assert ps.count * 0.006 ** 3 == pytest.approx(vol, rel=0.05)
    assert ps.total_volume() == pytest.approx(ps.count * 0.006 ** 3)
    assert ps.total_mass() == pytest.approx(700.0 * ps.total_volume())
    lo, hi = ps.positions.min(axis=0), ps.positions.max(axis=0)
    assert np.all(lo >= np.asarray(o["position"]) - 0.15) and np.all(hi <= np.asarray(o["position"]) + 0.15)


def test_particles_of_a_sphere_converge_to_its_volume_and_mass():
    lib = shared_library()
    r, rho = 0.1, 1200.0
    errs = []
    for h in (0.02, 0.01, 0.005):
        ps = prepare_object(obj("sphere", size=2 * r), kind="particles", spacing=h, density=rho,
                            cache=shared_cache(), library=lib)
        errs.append(abs(ps.total_mass() / (rho * 4 / 3 * np.pi * r ** 3) - 1))
    assert errs[-1] < 0.02 and errs[-1] < errs[0]


def test_warp_inside_test_agrees_with_exact_winding_number():
    from tpadsl.assets.particles import fill
    from tpadsl.assets.shapes import generate
    m = generate("gen:torus")
    pw = fill(m.vertices, m.faces, spacing=0.05, method="warp")
    pn = fill(m.vertices, m.faces, spacing=0.05, method="numpy")
    assert pw.count > 200
    assert np.array_equal(pw.positions, pn.positions)


def test_particles_default_density_and_spacing_from_scene_object():
    ps = prepare_object({"id": "a", "shape": "cube", "size": [0.32] * 3, "position": [0, 0.16, 0]},
                        kind="particles", cache=shared_cache(), library=shared_library())
    assert ps.spacing == pytest.approx(0.01) and ps.count == 32 ** 3 and ps.density == 1000.0
    j = ps.jittered(np.random.default_rng(0))
    assert np.max(np.abs(j.positions - ps.positions)) <= 0.25 * 0.01 + 1e-12


# ---- SDF -------------------------------------------------------------------------------------

def _sdf_sign_check(shape_id, lib, rng):
    o = obj(shape_id, size=0.4, position=(0.3, 0.2, 0.1))
    g = prepare_object(o, kind="sdf", resolution=48, cache=shared_cache(), library=lib)
    surf = prepare_object(o, kind="surface", cache=shared_cache(), library=lib)
    pts = rng.uniform(g.origin, g.upper, size=(1500, 3))
    wn = winding_numbers_numpy(surf.vertices, surf.faces, pts)
    truth_inside = wn >= 0.5
    d = g.sample(pts)
    # trilinear interpolation is only sign-exact away from the surface; near an open mesh's holes the
    # winding number is close to 1/2 and the fast approximation may round either way
    far = (np.abs(d) > 1.5 * g.spacing) & (np.abs(wn - 0.5) > 0.05)
    assert far.mean() > 0.5 and truth_inside[far].any() and (~truth_inside[far]).any()
    assert np.array_equal(d[far] < 0, truth_inside[far])
    return g, surf


@pytest.mark.parametrize("name", ["gen:torus", "cube", "cow.obj", "beetle.obj"])
def test_sdf_sign_at_sampled_points(name):
    if name.endswith(".obj"):
        need_meshes()
        name = file_shape(name)
    _sdf_sign_check(name, shared_library(), np.random.default_rng(7))


def test_sdf_of_sphere_against_analytic_distance():
    o = obj("sphere", size=0.5, position=(0, 1, 0))
    g = prepare_object(o, kind="sdf", resolution=48, cache=shared_cache(), library=shared_library())
    rng = np.random.default_rng(1)
    pts = rng.uniform(g.origin, g.upper, size=(2000, 3))
    exact = np.linalg.norm(pts - [0, 1, 0], axis=1) - 0.25
    assert np.max(np.abs(g.sample(pts) - exact)) < g.spacing      # within one grid cell
    assert g.sample(np.array([[0, 1, 0]]))[0] == pytest.approx(-0.25, abs=g.spacing)   # the kink at the centre
    assert g.sample(np.array([[3.0, 1, 0]]))[0] == pytest.approx(2.75, abs=0.02)    # outside the grid


# ---- CLI -------------------------------------------------------------------------------------

def _cli(*args):
    exe = Path(sys.executable).with_name("tpadsl")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600)


def test_cli_prepare_scenes_and_list(tmp_path):
    from tpadsl.compiler import compile_file
    from tpadsl.sampler import Sampler
    prog = compile_file(Path(__file__).resolve().parents[1] / "grammar" / "tpa_net.tpa")
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for i in range(2):
        (scenes / f"scene_{i:06d}.json").write_text(json.dumps(Sampler(prog).sample(seed=0, index=i)))
    cache = tmp_path / "cache"
    r = _cli("assets", "prepare", str(scenes), "--kinds", "surface,sdf", "--resolution", "24", "--cache-dir", str(cache))
    assert r.returncode == 0, r.stderr
    assert "artefacts ready" in r.stderr
    r = _cli("assets", "list", "--cache-dir", str(cache), "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {a["kind"] for a in doc["artefacts"]} == {"sdf"} and "gen:torus" in {s["id"] for s in doc["shapes"]}
    bad = tmp_path / "bad.json"
    bad.write_text('{"objects": [{"id": "x", "shape": "gen:nope", "size": [1,1,1], "position": [0,0,0]}]}')
    r = _cli("assets", "prepare", str(bad), "--cache-dir", str(cache))
    assert r.returncode == 1 and "unknown built-in shape 'gen:nope'" in r.stderr
