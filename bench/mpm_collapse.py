"""Granular column collapse against Lube et al. (2004) at several grid resolutions.

Runs the test set-up (tests/mpm_setups.py: aspect ratio 1, Drucker-Prager sand, friction
angle 30 deg, floor friction 0.3) at each ``--cells`` per column radius and prints the
runout (r_inf - r0) / r0 (Lube: 1.24), the deposit height H / r0, the flank slope (line fit
between 20 % and 80 % of the height) and the deposit profile.

    python bench/mpm_collapse.py --cells 8 12             # CPU, ~10 s and ~40 s
    python bench/mpm_collapse.py --device cuda:0 --cells 8 16 24 32 48
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
from mpm_setups import collapse_column, deposit_profile, flank_slope_deg  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--cells", type=int, nargs="*", default=[8, 12], help="cells per radius")
    ap.add_argument("--phi", type=float, default=30.0, help="friction angle [deg]")
    ap.add_argument("--floor-friction", type=float, default=0.3)
    ap.add_argument("--profile", action="store_true", help="print the deposit profile")
    args = ap.parse_args(argv)
    from tpadsl_warp_mpm.solver import init_warp

    init_warp()
    print(f"device {args.device}, phi {args.phi} deg, floor friction {args.floor_friction}")
    for n in args.cells:
        t0 = time.perf_counter()
        r0, r, y = collapse_column(n, args.phi, args.device, args.floor_friction)
        runout = (np.percentile(r, 99.5) - r0) / r0
        rc, h = deposit_profile(r, y)
        print(f"{n:3d} cells/r0 {len(r):8d} particles  runout {runout:5.3f} (Lube 1.24)  "
              f"H/r0 {h.max() / r0:5.3f}  flank slope {flank_slope_deg(r, y):5.1f} deg  "
              f"({time.perf_counter() - t0:6.1f} s)", flush=True)
        if args.profile:
            print("    r/r0 " + " ".join(f"{v:5.2f}" for v in rc / r0))
            print("    h/r0 " + " ".join(f"{v:5.2f}" for v in h / r0), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
