"""`--executor ray` (a local Ray started by the run) gives the same dataset, byte for byte, as the
local executor for the same seed: manifest, scene files, captions and simulation results."""

from __future__ import annotations

import hashlib

import pytest

from pipeline_util import manifest, run, scene_dirs

N = 2
SETTINGS = ["--set", "render.enabled=false", "--set", "verify.enforce=false", "--set", "gallery=false"]


def _digest(d):
    h = hashlib.sha256()
    for p in sorted(d.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(d)).encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def test_ray_and_local_executors_make_identical_datasets(tmp_path):
    pytest.importorskip("ray")
    local, ray_ds = tmp_path / "local", tmp_path / "ray"
    a = run(local, N, *SETTINGS)
    assert a.returncode == 0, a.stderr
    b = run(ray_ds, N, *SETTINGS, "--executor", "ray", "--set", "workers=2")
    assert b.returncode == 0, b.stderr
    assert "ray executor" in b.stderr
    assert scene_dirs(local) == scene_dirs(ray_ds) == [f"scene_{i:06d}" for i in range(N)]
    assert (local / "manifest.jsonl").read_bytes() == (ray_ds / "manifest.jsonl").read_bytes()
    assert len(manifest(ray_ds)) == N
    for name in scene_dirs(local):
        for f in ("scene.json", "captions.json", "record.json"):
            assert (local / "scenes" / name / f).read_bytes() == (ray_ds / "scenes" / name / f).read_bytes()
        sim_a, sim_b = local / "scenes" / name / "sim", ray_ds / "scenes" / name / "sim"
        assert sorted(p.name for p in (sim_a / "frames").iterdir()) == sorted(p.name for p in (sim_b / "frames").iterdir())
        for npz in sorted((sim_a / "frames").iterdir()):
            assert npz.read_bytes() == (sim_b / "frames" / npz.name).read_bytes(), npz
