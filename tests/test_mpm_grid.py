"""Resolution from the scene (issue 13): dx from the smallest simulated object, a grid that
covers where the material can go in the clip rather than the whole domain plus margins."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("warp")
pytest.importorskip("tpadsl_warp_mpm")

from test_mpm_basics import _scene  # noqa: E402

from tpadsl.backends import BackendError, load_backend  # noqa: E402
from tpadsl.scene import as_scene  # noqa: E402
from tpadsl_warp_mpm.scene import grid_for, read_scene, reach_box  # noqa: E402


def test_auto_dx_resolves_the_smallest_object_and_grid_skips_empty_space():
    setup = read_scene(as_scene(_scene("fluid", boundary="floor", frames=12)))   # 0.24 m blob
    dx, origin, shape, walls = grid_for(setup, resolution="auto", floor_margin=0.5,
                                        cells_across=12, duration=0.1)
    assert dx == pytest.approx(0.24 / 12)
    lo, hi = reach_box(setup, 0.1)
    margin_lo, margin_hi = np.array([-1.0, 0.0, -1.0]), np.array([1.0, 1.5, 1.0])
    np.testing.assert_allclose(walls.lo, np.maximum(lo * [1, 0, 1], margin_lo))
    np.testing.assert_allclose(walls.hi, np.minimum(hi, margin_hi))
    assert walls.lo[1] == 0.0                       # the floor stays where it is drawn
    full = np.ceil((margin_hi - margin_lo) / dx) + 7          # domain + 0.5 margins
    assert np.prod(shape) < 0.5 * np.prod(full)
    # a short clip needs less grid than a long one
    _, _, short, _ = grid_for(setup, resolution="auto", floor_margin=0.5, duration=0.1)
    _, _, long_, _ = grid_for(setup, resolution="auto", floor_margin=0.5, duration=2.0)
    assert np.prod(short) < np.prod(long_)


def test_node_cap_coarsens_the_grid_and_says_so():
    setup = read_scene(as_scene(_scene("fluid", boundary="box")))
    dx, _, shape, _ = grid_for(setup, resolution="auto", floor_margin=0.5, cells_across=40,
                               max_nodes=200_000)
    assert np.prod(shape) <= 200_000 and dx > 0.24 / 40 and setup.extra["dx_capped"]


def test_auto_run_reports_particles_and_cost(tmp_path):
    sim = load_backend("warp-mpm", cells_across=6, duration=0.1)
    res = sim.run(_scene("fluid", boundary="floor", frames=12), out_dir=tmp_path / "o",
                  device="cpu")
    p = res.parameters
    assert p["resolution"] == "auto" and p["dx"] == pytest.approx(0.04)
    assert sum(p["particles"].values()) == p["n_particles"] > 100
    with pytest.raises(BackendError, match="cells_across"):
        load_backend("warp-mpm", cells_across=0)
