"""Throughput of the warp-mpm solver: particle-substeps per second.

A block of particles (8 per cell) falls and splashes in a closed box; "fluid" is the
weakly compressible fluid (no SVD), "svd" the fixed-corotated elastic solid (one 3x3 SVD per
particle per substep in the stress, like snow / sand). Compile time is excluded (warm-up).

    python bench/mpm_bench.py                      # CPU, 8k / 32k / 128k particles
    python bench/mpm_bench.py --device cuda:0      # GPU, 128k / 1M / 4M particles
    python bench/mpm_bench.py --counts 1000000 --seconds 5
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def build(material: str, n_target: int, device: str, sort_every: int = 4):
    from tpadsl_warp_mpm.materials import material_from_features
    from tpadsl_warp_mpm.particles import fill_box
    from tpadsl_warp_mpm.solver import MpmSolver, ParticleBlock, Walls

    cells = n_target / 8.0                       # 2 x 2 x 2 particles per cell
    side = int(round((cells / 2.0) ** (1.0 / 3.0)))  # block: side x 2 side x side cells
    dx = 1.0 / (2 * side)                        # box 1 x 1.5 x 1 m, block 0.5 x 1 x 0.5 m
    spec = {"fluid": {"material": "fluid", "youngs_modulus": 2e5, "density": 1000.0},
            "svd": {"material": "elastic", "youngs_modulus": 1e5, "poisson_ratio": 0.3,
                    "density": 1000.0}}[material]
    mat = material_from_features(spec)
    lo, hi = np.zeros(3), np.array([1.0, 1.5, 1.0])
    origin = lo - 3 * dx
    shape = tuple(int(s) for s in np.ceil((hi - lo) / dx).astype(int) + 7)
    s = MpmSolver(device=device, dx=dx, origin=origin, shape=shape, materials=[mat],
                  walls=Walls(lo=tuple(lo), hi=tuple(hi)), sort_every=sort_every)
    x, vol = fill_box((0.25, 0.05, 0.25), (0.75, 1.05, 0.75), dx / 2)
    s.set_particles([ParticleBlock(positions=x, velocity=np.zeros(3), volume=vol, material=0,
                                   owner=0)])
    return s


def measure(material: str, n: int, device: str, seconds: float, sort_every: int = 4) -> dict:
    wp = __import__("warp")
    s = build(material, n, device, sort_every)
    frame = 1.0 / 120.0
    s.advance(frame)                             # compile + warm-up (graph capture on CUDA)
    wp.synchronize_device(device)
    steps, t0 = 0, time.perf_counter()
    while True:
        k, _ = s.advance(frame)
        steps += k
        wp.synchronize_device(device)
        el = time.perf_counter() - t0
        if el >= seconds:
            break
    s.check(frame=0)
    return {"material": material, "particles": s.n, "grid": list(s.shape), "substeps": steps,
            "seconds": el, "dt": s.stats.dt, "graph": s.stats.graph,
            "particle_substeps_per_s": s.n * steps / el}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--counts", type=int, nargs="*")
    ap.add_argument("--seconds", type=float, default=3.0, help="timed seconds per case")
    ap.add_argument("--materials", nargs="*", default=["fluid", "svd"])
    ap.add_argument("--sort-every", type=int, default=4, help="frames between sorts (0: never)")
    ap.add_argument("--json", action="store_true", help="one JSON line per case")
    args = ap.parse_args(argv)
    from tpadsl_warp_mpm.solver import init_warp

    init_warp()
    counts = args.counts or ([8_000, 32_000, 128_000] if args.device == "cpu"
                             else [128_000, 1_000_000, 4_000_000])
    print(f"device {args.device}", file=sys.stderr)
    for m in args.materials:
        for n in counts:
            r = measure(m, n, args.device, args.seconds, args.sort_every)
            if args.json:
                print(json.dumps(r), flush=True)
            else:
                print(f"{r['material']:6s} {r['particles']:>9d} particles  grid "
                      f"{'x'.join(map(str, r['grid'])):>12s}  {r['substeps']:5d} substeps  "
                      f"{r['particle_substeps_per_s'] / 1e6:9.2f} M particle-substeps/s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
