"""The simulation-result format: round trips, atomic writes, validation errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tpadsl.errors import TpaError
from tpadsl.simresult import (
    FORMAT_VERSION, MANIFEST_NAME, MeshFrame, ObjectKind, ParticleFrame, Provenance, SimResult,
    SimResultError, SimResultWriter, Topology, hash_scene, split_particles,
)

G = 9.81  # [m/s^2]
FPS = 24.0
TRI = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
QUAD = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], dtype=np.float32)


def _prov() -> Provenance:
    return Provenance(simulator="test-sim", simulator_version="1.2.3", device="cpu",
                      scene_sha256=hash_scene({"objects": []}))


def _write_sample(path, n_frames: int = 5) -> None:
    """Floor (static), a falling quad (constant topology), a remeshed blob and free-fall sand."""
    rng = np.random.default_rng(np.random.SeedSequence(0, spawn_key=(0,)))
    sand0 = rng.uniform(0.0, 1.0, size=(50, 3)).astype(np.float32) + [0, 2, 0]
    with SimResultWriter(path, fps=FPS, provenance=_prov(),
                         parameters={"gravity": [0, -G, 0], "young_modulus": 1e5}) as w:
        w.add_mesh("floor", faces=TRI, vertices=QUAD, static=True)
        w.add_mesh("plate", faces=TRI)
        w.add_mesh("blob")
        w.add_particles("sand", velocities=True)
        for i in range(n_frames):
            t = i / FPS
            drop = np.float32(-0.5 * G * t * t)
            n = 3 + i  # the blob's surface gains a vertex and a face every frame
            verts = np.zeros((n, 3), np.float32)
            verts[:, 0] = np.arange(n)
            faces = np.array([[0, j, j + 1] for j in range(1, n - 1)], dtype=np.int32)
            w.write_frame(
                time=t,
                vertices={"plate": QUAD + [0, 1 + drop, 0], "blob": verts},
                faces={"blob": faces},
                positions={"sand": sand0 + [0, drop, 0]},
                velocities={"sand": np.tile([0, -G * t, 0], (50, 1))},
            )
        w.set_timing(wall_s=0.01, substeps=10, dt=1 / (FPS * 10))


def test_round_trip(tmp_path):
    path = tmp_path / "out" / "sim"
    _write_sample(path)
    res = SimResult.open(path)
    assert res.n_frames == len(res) == 5
    assert res.fps == FPS
    np.testing.assert_allclose(res.times, np.arange(5) / FPS)
    kinds = {o.id: (o.kind, o.static, o.topology) for o in res.objects}
    assert kinds == {
        "floor": (ObjectKind.MESH, True, Topology.CONSTANT),
        "plate": (ObjectKind.MESH, False, Topology.CONSTANT),
        "blob": (ObjectKind.MESH, False, Topology.VARYING),
        "sand": (ObjectKind.PARTICLES, False, None),
    }
    assert res.object("plate").n_vertices == 4 and res.object("blob").n_vertices is None
    assert res.object("sand").n_particles == 50 and res.object("sand").velocities

    last = res.frame(-1)
    assert list(last) == ["floor", "plate", "blob", "sand"]
    floor, plate, blob, sand = last.values()
    assert isinstance(floor, MeshFrame) and isinstance(sand, ParticleFrame)
    np.testing.assert_array_equal(floor.vertices, QUAD)
    np.testing.assert_array_equal(plate.faces, TRI)
    assert plate.vertices.dtype == np.float32 and plate.faces.dtype == np.int32
    t = 4 / FPS  # free fall from rest: y(t) = y0 - g t^2 / 2, v(t) = -g t
    np.testing.assert_allclose(plate.vertices[:, 1], 1 - 0.5 * G * t * t, rtol=1e-6)
    np.testing.assert_allclose(sand.velocities[:, 1], -G * t, rtol=1e-6)
    assert blob.vertices.shape == (7, 3) and blob.faces.shape == (5, 3)
    with pytest.raises(ValueError):
        plate.vertices[0, 0] = 1.0  # frames are read-only views of the file

    assert res.timing.substeps == 10
    assert res.parameters["gravity"] == [0, -G, 0]
    prov = res.provenance
    assert (prov.simulator, prov.simulator_version, prov.device) == ("test-sim", "1.2.3", "cpu")
    meta = res.meta
    assert meta["units"] == {"length": "m", "time": "s", "mass": "kg"}
    assert meta["version"] == FORMAT_VERSION and meta["format"] == "tpadsl.simresult"
    assert sum(1 for _ in res.frames()) == 5
    with pytest.raises(IndexError):
        res.frame(5)


def test_open_accepts_manifest_path(tmp_path):
    _write_sample(tmp_path / "sim", n_frames=2)
    assert SimResult.open(tmp_path / "sim" / MANIFEST_NAME).n_frames == 2


def test_particles_with_object_ids_split_and_join(tmp_path):
    rng = np.random.default_rng(np.random.SeedSequence(1, spawn_key=(0,)))
    x = rng.normal(size=(30, 3)).astype(np.float32)
    owner = np.repeat(np.arange(3), 10)
    rng.shuffle(owner)
    ids = ("water", "sand", "snow")
    with SimResultWriter(tmp_path / "sim", fps=10, provenance=_prov()) as w:
        for oid in ids:
            w.add_particles(oid)
        w.add_particles("pile", positions=np.zeros((4, 3)), static=True)
        w.write_frame(positions=split_particles(x, owner, ids))
        w.set_timing(wall_s=0, substeps=1, dt=0.1)
    ps = SimResult.open(tmp_path / "sim").particles(0)
    assert ps.object_ids == ("water", "sand", "snow", "pile") and ps.velocities is None
    assert ps.positions.shape == (34, 3)
    for k, oid in enumerate(ids):
        np.testing.assert_array_equal(ps.positions[ps.object_index == k], x[owner == k])
    assert (ps.object_index == 3).sum() == 4


def test_exception_in_writer_leaves_nothing(tmp_path):
    path = tmp_path / "sim"
    with pytest.raises(RuntimeError, match="solver blew up"):
        with SimResultWriter(path, fps=FPS, provenance=_prov()) as w:
            w.add_mesh("plate", faces=TRI)
            w.write_frame(vertices={"plate": QUAD})
            w.set_timing(wall_s=0, substeps=1, dt=0.01)
            raise RuntimeError("solver blew up")
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []  # the hidden temporary directory is gone too


def test_nothing_visible_until_close(tmp_path):
    path = tmp_path / "sim"
    w = SimResultWriter(path, fps=FPS, provenance=_prov())
    w.add_mesh("plate", faces=TRI)
    w.write_frame(vertices={"plate": QUAD})
    w.set_timing(wall_s=0, substeps=1, dt=0.01)
    assert not path.exists()
    with pytest.raises(SimResultError, match="no simulation result"):
        SimResult.open(path)
    res = w.close()
    assert path.is_dir() and res.n_frames == 1
    assert [p.name for p in tmp_path.iterdir()] == ["sim"]


def test_existing_result_needs_overwrite(tmp_path):
    path = tmp_path / "sim"
    _write_sample(path, n_frames=2)
    with pytest.raises(SimResultError, match="already exists"):
        SimResultWriter(path, fps=FPS, provenance=_prov())
    with SimResultWriter(path, fps=FPS, provenance=_prov(), overwrite=True) as w:
        w.add_particles("dust")
        w.write_frame(positions={"dust": np.zeros((1, 3))})
        w.set_timing(wall_s=0, substeps=1, dt=0.01)
    assert [o.id for o in SimResult.open(path).objects] == ["dust"]
    assert [p.name for p in tmp_path.iterdir()] == ["sim"]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"vertices": {"plate": np.zeros((4, 2))}}, r"expected an \(N, 3\) array"),
    ({"vertices": {"plate": np.full((4, 3), np.nan)}}, "NaN"),
    ({"vertices": {"plate": np.zeros((2, 3))}}, "faces index vertex 3"),
    ({}, "no vertices given"),
    ({"vertices": {"plate": QUAD, "ghost": QUAD}}, "unexpected vertices for \\['ghost'\\]"),
])
def test_writer_rejects_bad_frames(tmp_path, kwargs, message):
    w = SimResultWriter(tmp_path / "sim", fps=FPS, provenance=_prov())
    w.add_mesh("plate", faces=TRI)
    with pytest.raises(SimResultError, match=message):
        w.write_frame(**kwargs)
    w.abort()
    assert list(tmp_path.iterdir()) == []


def test_writer_rejects_time_going_back_and_late_objects(tmp_path):
    w = SimResultWriter(tmp_path / "sim", fps=FPS, provenance=_prov())
    w.add_particles("p")
    w.write_frame(time=1.0, positions={"p": np.zeros((1, 3))})
    with pytest.raises(SimResultError, match="must be finite and after"):
        w.write_frame(time=1.0, positions={"p": np.zeros((1, 3))})
    with pytest.raises(SimResultError, match="before the first frame"):
        w.add_particles("q")
    with pytest.raises(SimResultError, match="set_timing"):
        w.close()
    assert not (tmp_path / "sim").exists()


def _corrupt(tmp_path, edit) -> str:
    path = tmp_path / "sim"
    _write_sample(path, n_frames=3)
    manifest = path / MANIFEST_NAME
    doc = json.loads(manifest.read_text())
    edit(doc)
    manifest.write_text(json.dumps(doc))
    return str(manifest)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.pop("fps"), "'fps' is a required property"),
    (lambda d: d["units"].update(length="mm"), "at units/length: 'm' was expected"),
    (lambda d: d["objects"][1].update(kind="cloth"), "at objects/1/kind"),
    (lambda d: d["objects"][0].update(topology="varying"), "at objects/0/topology"),
    (lambda d: d["frame_times"].pop(), "frame_times has 2 entries, n_frames is 3"),
    (lambda d: d["frame_files"].__setitem__(0, "../../etc/passwd.npz"), "at frame_files/0"),
    (lambda d: d.update(version=FORMAT_VERSION + 1), "upgrade tpadsl"),
])
def test_corrupted_manifest_names_the_file(tmp_path, edit, message):
    manifest = _corrupt(tmp_path, edit)
    with pytest.raises(SimResultError, match=message) as info:
        SimResult.open(tmp_path / "sim")
    assert str(info.value).startswith(f"error: {manifest}: ")
    assert isinstance(info.value, TpaError)


def test_invalid_json_reports_line_and_column(tmp_path):
    path = tmp_path / "sim"
    _write_sample(path, n_frames=1)
    (path / MANIFEST_NAME).write_text('{\n  "format": ,\n}')
    with pytest.raises(SimResultError, match=r"result\.json:2:13: invalid JSON"):
        SimResult.open(path)


def test_missing_frame_file_names_it(tmp_path):
    path = tmp_path / "sim"
    _write_sample(path, n_frames=2)
    (path / "frames" / "000001.npz").unlink()
    res = SimResult.open(path)
    res.frame(0)
    with pytest.raises(SimResultError, match=r"000001\.npz: frame 1 is missing"):
        res.frame(1)


def test_hash_scene_is_canonical():
    a = {"objects": [{"id": "a", "mass": 1.0}], "seed": 3}
    b = {"seed": 3, "objects": [{"mass": 1.0, "id": "a"}]}
    assert hash_scene(a) == hash_scene(b) != hash_scene({**a, "seed": 4})
    assert len(hash_scene(a)) == 64
