"""Where a warp-mpm substep spends its time: each kernel of the substep timed on its own.

Builds the same splashing block as ``mpm_bench.py``, lets it fall for a few frames, then
launches each kernel of one substep ``--reps`` times in isolation (synchronising around
each batch) and prints milliseconds per launch and nanoseconds per particle. ``--order``
re-orders the particles first (``sorted``: by cell, as the solver does; ``random``: a
random permutation; ``lattice``: the initial lattice order) to show how the particle order
affects the scatter (P2G atomics) and gather (G2P).

    python bench/mpm_profile.py --device cuda:0 --count 1048576
    python bench/mpm_profile.py --device cpu --count 32000 --reps 5
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

sys.path.insert(0, __import__("os").path.dirname(__file__))
from mpm_bench import build  # noqa: E402


def _time(wp, device, fn, reps):
    fn()
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    wp.synchronize_device(device)
    return (time.perf_counter() - t0) / reps


def reorder(s, perm_np):
    wp = s.wp
    perm = wp.array(perm_np.astype(np.int32), dtype=int, device=s.device)
    from tpadsl_warp_mpm.solver import _gather

    for name in ("x", "v", "C", "F", "Jp", "mat", "owner", "body", "mass", "vol", "pid"):
        arr = getattr(s, name)
        src = wp.clone(arr)
        _gather(wp, arr, src, perm, s.device)


def profile(material, n, device, reps, order, frames):
    wp = __import__("warp")
    s = build(material, n, device, sort_every=0)
    for _ in range(frames):
        s.advance(1.0 / 120.0)
    if order == "sorted":
        s.sort()
    elif order == "random":
        reorder(s, np.random.default_rng(0).permutation(s.n))
    elif order == "lattice":
        reorder(s, np.argsort(s.pid.numpy()))
    # dt = 0: particles stay put between repetitions (the same work per launch)
    launches = dict(s.substep_launches(0.0), sort=s.sort)
    rows = {}
    for name, fn in launches.items():
        rows[name] = _time(wp, device, fn, reps)
    sub = sum(v for k, v in rows.items() if k != "sort")
    print(f"{material} {s.n} particles, grid {'x'.join(map(str, s.shape))}, order {order}, "
          f"device {device}")
    for name, t in rows.items():
        print(f"  {name:12s} {t * 1e3:9.3f} ms  {t / s.n * 1e9:8.2f} ns/particle")
    print(f"  {'substep':12s} {sub * 1e3:9.3f} ms  -> {s.n / sub / 1e6:9.1f} M particle-substeps/s "
          f"(kernels only, no sort)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--count", type=int, nargs="*", default=[32000])
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--frames", type=int, default=6, help="frames to fall before timing")
    ap.add_argument("--materials", nargs="*", default=["fluid"])
    ap.add_argument("--order", nargs="*", default=["sorted"],
                    choices=["sorted", "random", "lattice", "asis"])
    args = ap.parse_args(argv)
    from tpadsl_warp_mpm.solver import init_warp

    init_warp()
    for m in args.materials:
        for n in args.count:
            for order in args.order:
                profile(m, n, args.device, args.reps, order, args.frames)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
