"""Particle counts, grid and cost of sampled MPM scenes at the scene-chosen resolution.

    .venv/bin/python bench/mpm_scenes.py [--scenes 10] [--cells-across 10] [--duration 0.25]
                                         [--device cpu|cuda:0]

Samples scenes of the default grammar (seed 0) that the MPM family simulates and runs each with
warp-mpm at ``resolution="auto"`` (dx = the smallest simulated object's smallest extent /
``--cells-across``; a grid fitted to where the material can go in the clip, see docs/mpm.md),
printing dx, the grid against the old domain-plus-margins grid at the same dx, the particles
per object, substeps per frame and the cost (wall seconds, particle-substeps per second).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tpadsl.backends import load_backend
from tpadsl.compiler import compile_file
from tpadsl.sampler import Sampler

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--cells-across", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=0.25)
    ap.add_argument("--device", default="cpu")
    args = ap.parse_args(argv)
    sampler = Sampler(compile_file(ROOT / "grammar" / "tpa_net.tpa"))
    sim = load_backend("warp-mpm", cells_across=args.cells_across, duration=args.duration)
    done = index = 0
    total = []
    with tempfile.TemporaryDirectory() as tmp:
        sim.prepare(cache_dir=Path(tmp) / "cache", device=args.device)
        while done < args.scenes and index < 20 * args.scenes:
            scene = sampler.sample(seed=0, index=index)
            index += 1
            if scene.get("simulator") != "mpm":
                continue
            t0 = time.perf_counter()
            res = sim.run(scene, out_dir=Path(tmp) / f"s{index}", device=args.device)
            wall = time.perf_counter() - t0
            p = res.parameters
            dom = scene["domain"]
            ext = np.subtract(dom["max"], dom["min"])
            old = np.prod(np.ceil(ext * [2, 1.5, 2] / p["dx"]) + 7)     # domain + 0.5 margins
            nodes = int(np.prod(p["grid_shape"]))
            n, sub = p["n_particles"], res.timing.substeps * (res.n_frames - 1)
            total.append((n, sub, wall))
            print(f"scene {index - 1:3d}: dx {100 * p['dx']:.2f} cm, grid {p['grid_shape']} "
                  f"({nodes / 1e6:.2f} M nodes, {nodes / old:.0%} of domain+margins), "
                  f"{n} particles {p['particles']}, {res.timing.substeps} substeps/frame, "
                  f"{wall:.1f} s ({n * sub / wall / 1e6:.2f} M particle-substeps/s)"
                  f"{' (dx capped)' if p['dx_capped'] else ''}", flush=True)
            done += 1
    if total:
        n, sub, wall = np.array(total).T
        print(f"{done} scenes: median {int(np.median(n))} particles, median {np.median(wall):.1f} s "
              f"for {args.duration} s simulated on {args.device}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
