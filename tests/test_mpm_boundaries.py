"""Walls and colliders act at their true surfaces (issue 13): settled material rests on the
floor the renderer draws, not up to a cell under it, for every boundary condition."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("warp")
pytest.importorskip("tpadsl_warp_mpm")

from mpm_setups import block, make_solver  # noqa: E402

from tpadsl_warp_mpm.materials import material_from_features  # noqa: E402

WATER = {"material": "fluid", "youngs_modulus": 2e5, "density": 1000.0}
SAND = {"material": "sand", "youngs_modulus": 3.5e5, "poisson_ratio": 0.3, "density": 1600.0}


@pytest.mark.parametrize("condition", ["sticky", "slip", "separate"])
@pytest.mark.parametrize("features", [WATER, SAND], ids=["water", "sand"])
def test_settled_material_rests_on_the_walls(features, condition, mpm_device):
    """A column dropped 2.5 cells onto the floor of a box whose walls are not on grid nodes
    (0.29 m / 0.02 m): over 0.4 s no particle gets more than 0.05 dx behind any wall."""
    dx = 0.02
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([0.29, 0.5, 0.29])
    s = make_solver(materials=[material_from_features(features)], dx=dx, lo=lo, hi=hi,
                    condition=condition, friction=0.3, device=mpm_device)
    s.set_particles([block((0.05, 0.05, 0.05), (0.24, 0.25, 0.24), dx / 2,
                           velocity=(0.0, -1.0, 0.0))])
    worst = np.inf
    for f in range(40):
        s.advance(0.01, frame=f)
        s.check(frame=f)
        x = s.positions()
        worst = min(worst, ((x - lo) / dx).min(), ((hi - x) / dx).min())
    assert worst >= -0.05, f"a particle {-worst:.3f} dx behind a wall"
    assert ((x[:, 1] - lo[1]) / dx).min() < 0.6          # and it does rest on the floor


def test_particles_stay_out_of_a_collider(mpm_device):
    """Water poured onto a sphere collider: no particle ends inside the sphere."""
    from tpadsl_warp_mpm.solver import Collider

    dx = 0.02
    c, r = np.array([0.15, 0.1, 0.15]), 0.08
    s = make_solver(materials=[material_from_features(WATER)], dx=dx, lo=(0, 0, 0),
                    hi=(0.3, 0.5, 0.3), device=mpm_device,
                    colliders=[Collider(shape="ellipsoid", center=tuple(c), half=(r, r, r),
                                        condition="slip")])
    s.set_particles([block((0.08, 0.22, 0.08), (0.22, 0.34, 0.22), dx / 2)])
    inside_worst = np.inf
    for f in range(30):
        s.advance(0.01, frame=f)
        x = s.positions()
        inside_worst = min(inside_worst, ((np.linalg.norm(x - c, axis=1) - r) / dx).min())
    assert inside_worst >= -0.05, f"a particle {-inside_worst:.3f} dx inside the collider"


def test_scene_floor_is_where_the_renderer_draws_it(tmp_path):
    """Through the backend: a fluid scene on a Floor boundary settles on y = 0 (the plane the
    Blender backend draws), none of it below by more than 0.05 dx."""
    from test_mpm_basics import _scene

    from tpadsl.backends import load_backend

    sim = load_backend("warp-mpm", resolution=24)
    sim.prepare(cache_dir=Path(os.environ.get("TPADSL_CACHE_DIR", tmp_path)), device="cpu")
    res = sim.run(_scene("fluid", boundary="floor", frames=24), out_dir=tmp_path / "o",
                  device="cpu")
    dx = res.parameters["dx"]
    ys = np.array([res.frame(f)["TargetObj_0"].positions[:, 1].min() for f in range(res.n_frames)])
    assert ys.min() >= -0.05 * dx and ys[-1] < 0.6 * dx
