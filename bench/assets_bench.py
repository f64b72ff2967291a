"""Asset preparation time per shared mesh (and per built-in shape), cold and cached.

    .venv/bin/python bench/assets_bench.py [--quality Medium] [--spacing 0.005] [--size 0.3]
                                           [--meshes DIR] [--only NAME ...] [--no-builtins]

Cold: a fresh artefact cache (a temporary directory), so every tet mesh is made by fTetWild, every
particle fill and SDF by Warp. Cached: the same preparation again in the same process (artefacts
from the cache, the surface from the in-process memo; a new process reads the mesh file once more:
the "load" column of the cold pass). Columns are seconds; "load" is reading, cleaning and
normalising the surface (never written to the artefact cache).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _time(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def _prepare_all(shape, lib, cache, args):
    from tpadsl.assets import prepare_object
    o = {"id": shape, "shape": shape, "size": [args.size] * 3, "position": [0.0, args.size / 2, 0.0]}
    row = {}
    row["load"], surf = _time(lambda: prepare_object(o, kind="surface", cache=cache, library=lib))
    row["tet"], tet = _time(lambda: prepare_object(o, kind="tet", quality=args.quality, cache=cache, library=lib))
    row["particles"], ps = _time(lambda: prepare_object(o, kind="particles", spacing=args.spacing, cache=cache,
                                                        library=lib))
    row["sdf"], _ = _time(lambda: prepare_object(o, kind="sdf", resolution=args.resolution, cache=cache, library=lib))
    row["tets"], row["particles_n"] = len(tet.tets), ps.count
    m = surf.to_trimesh()
    row["tet/mesh vol"] = tet.volume() / m.volume if m.is_watertight else float("nan")
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", default=str(ROOT.parent / "shared" / "data" / "meshes"))
    ap.add_argument("--quality", default="Medium", help="tet quality preset (default Medium)")
    ap.add_argument("--spacing", type=float, default=0.005, help="particle spacing [m] (default 0.005)")
    ap.add_argument("--size", type=float, default=0.3, help="object size [m] (default 0.3)")
    ap.add_argument("--resolution", type=int, default=64, help="SDF nodes along the longest axis (default 64)")
    ap.add_argument("--only", nargs="*", default=None, help="only these mesh file names / shape ids")
    ap.add_argument("--no-builtins", action="store_true", help="skip the built-in shapes")
    args = ap.parse_args(argv)

    import warnings
    warnings.filterwarnings("ignore")
    from tpadsl.assets import ArtifactCache, AssetError, Library, builtin_ids, ftetwild_calls, tool_versions
    meshes = Path(args.meshes)
    files = sorted(p for p in meshes.iterdir() if p.is_file()) if meshes.is_dir() else []
    shapes = [f"file:{p}" for p in files] + ([] if args.no_builtins else builtin_ids())
    if args.only:
        shapes = [s for s in shapes if s in args.only or Path(s.split(":", 1)[-1]).name in args.only]
    lib = Library(roots=[meshes])
    print(f"tools: {tool_versions()}")
    print(f"quality={args.quality} spacing={args.spacing} m size={args.size} m sdf resolution={args.resolution}")
    hdr = (f"{'shape':24s} {'pass':6s} {'load':>6s} {'tet':>7s} {'parts':>6s} {'sdf':>6s} {'total':>7s} "
           f"{'tets':>7s} {'particles':>9s} {'tetvol/vol':>10s}")
    print(hdr)
    totals = {"cold": 0.0, "cached": 0.0}
    with tempfile.TemporaryDirectory(prefix="tpadsl-assets-bench-") as tmp:
        cache = ArtifactCache(tmp)
        for shape in shapes:
            name = Path(shape.split(":", 1)[1]).name if shape.startswith("file:") else shape
            for label in ("cold", "cached"):
                calls = ftetwild_calls()
                try:
                    r = _prepare_all(shape, lib, cache, args)
                except AssetError as e:
                    print(f"{name:24s} {label:6s} {e}")
                    break
                total = r["load"] + r["tet"] + r["particles"] + r["sdf"]
                totals[label] += total
                ran = ftetwild_calls() - calls
                print(f"{name:24s} {label:6s} {r['load']:6.2f} {r['tet']:7.2f} {r['particles']:6.2f} {r['sdf']:6.2f} "
                      f"{total:7.2f} {r['tets']:7d} {r['particles_n']:9d} {r['tet/mesh vol']:10.4f}"
                      f"{'' if label == 'cold' or ran == 0 else '  (fTetWild ran!)'}")
                sys.stdout.flush()
    print(f"total: cold {totals['cold']:.1f} s, cached {totals['cached']:.1f} s over {len(shapes)} shapes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
