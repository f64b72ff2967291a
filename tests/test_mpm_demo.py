"""Every material of the default grammar runs 2 s of a sampled demo scene on CPU without
divergence (SimulationFailed would be raised), and the result is well formed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("warp")
pytest.importorskip("tpadsl_warp_mpm")

from tpadsl.backends import load_backend  # noqa: E402
from tpadsl.compiler import compile_file  # noqa: E402
from tpadsl.sampler import Sampler  # noqa: E402

GRAMMAR = Path(__file__).resolve().parents[1] / "grammar" / "tpa_net.tpa"
MATERIALS = ("elastic", "rigid", "fluid", "snow", "mud", "sand", "granular")


@pytest.fixture(scope="module")
def demo_scenes():
    """The first sampled MPM scene (seed 0) in which each material occurs."""
    sampler = Sampler(compile_file(GRAMMAR))
    found: dict[str, dict] = {}
    for i in range(200):
        scene = sampler.sample(seed=0, index=i)
        scene = scene.to_json() if hasattr(scene, "to_json") else scene
        if scene["simulator"] != "mpm":
            continue
        for o in scene["objects"]:
            m = o.get("binds", {}).get("material")
            if m in MATERIALS and m not in found:
                found[m] = scene
        if len(found) == len(MATERIALS):
            break
    return found


@pytest.mark.parametrize("material", MATERIALS)
def test_material_runs_two_seconds(material, demo_scenes, tmp_path):
    assert material in demo_scenes, f"no sampled MPM scene with {material}"
    scene = demo_scenes[material]
    sim = load_backend("warp-mpm", resolution=24, duration=2.0)
    res = sim.run(scene, out_dir=tmp_path, device="cpu")
    assert res.n_frames == 49 and res.times[-1] == pytest.approx(2.0)
    ids = {o.id for o in res.objects}
    for o in scene["objects"]:
        assert o["id"] in ids
    last = res.particles(-1)
    assert np.isfinite(last.positions).all()
    assert last.positions[:, 1].min() > -0.2          # nothing fell through the floor
