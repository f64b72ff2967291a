"""Render benchmark: core-seconds per frame per view of the Blender backend at 256x256.

    .venv/bin/python bench/render_bench.py [--views 2] [--frames 4] [--samples N] [--scene-index 1]

Samples a scene of the default grammar, writes a kinematic simulation result for it, renders it
with Cycles + denoising (the default engine, default samples unless --samples) and with the
Workbench preview, and prints per (view, frame) the CPU time of the Blender process in
core-seconds (all threads), for the colour image alone and with every annotation pass (depth,
segmentation, normals, flow: for the preview engine these come from an extra 1-sample Cycles
render). Setup (scene build) is printed separately. Target: <= 1 core-second per 256^2 frame per
view with Cycles (Kubric reports ~1 CPU-second per frame).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from tpadsl.backends import load_backend
from tpadsl.compiler import compile_file
from tpadsl.sampler import Sampler
from tpadsl_blender.kinematic import write_kinematic_result

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=2)
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--samples", type=int, default=None, help="Cycles samples (default: the backend's)")
    ap.add_argument("--scene-index", type=int, default=1)
    ap.add_argument("--resolution", type=int, default=256)
    args = ap.parse_args(argv)
    scene = Sampler(compile_file(ROOT / "grammar" / "tpa_net.tpa")).sample(seed=0, index=args.scene_index)
    res = (args.resolution, args.resolution)
    print(f"scene {args.scene_index}: {len(scene['objects'])} objects, {args.views} views x "
          f"{args.frames} frames at {res[0]}x{res[1]}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        sim = write_kinematic_result(scene, tmp, n_frames=args.frames)
        runs = [("cycles", {"engine": "cycles"}), ("workbench", {"engine": "workbench"})]
        for label, opts in runs:
            if args.samples and label == "cycles":
                opts["samples"] = args.samples
            r = load_backend("blender", **opts)
            r.render(scene, sim, out_dir=Path(tmp) / label, views=args.views, device="cpu",
                     resolution=res)
            m = json.loads((Path(tmp) / label / "render.json").read_text())
            t = m["timing"]
            denoise = " + denoise" if m["denoise"] and label == "cycles" else ""
            spp = f" ({m['samples']} spp)" if label == "cycles" else ""
            print(f"{label}{denoise}{spp}: "
                  f"{t['frame_rgb_cpu_s']:.2f} core-s/frame/view colour only, "
                  f"{t['frame_cpu_s']:.2f} with all annotation passes "
                  f"(wall {t['frame_wall_s']:.2f} s); setup {t['setup_cpu_s']:.2f} core-s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
