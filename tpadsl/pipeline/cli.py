"""Command-line parts of the pipeline: ``tpadsl run``, ``tpadsl export``, ``tpadsl gallery``.
Importing this module is cheap; the pipeline loads when a command runs."""

from __future__ import annotations

import sys

EXIT_OK, EXIT_INPUT, EXIT_USAGE = 0, 1, 2


def add_commands(sub) -> None:
    r = sub.add_parser("run", help="make a dataset: sample, simulate, verify, caption, render (resumable)")
    r.add_argument("grammar", nargs="?", help=".tpa or IR .json (default: the embedded TPA-Net grammar)")
    r.add_argument("-n", "--count", type=int, default=None, help="scenes in the dataset (default 4)")
    r.add_argument("-o", "--output", required=True, metavar="DATASET", help="dataset directory (created or resumed)")
    r.add_argument("--seed", type=int, default=None, help="dataset seed (default 0)")
    r.add_argument("--views", type=int, default=None, help="camera views per scene (default 4)")
    r.add_argument("--frames", type=int, default=None, help="simulated frames per scene (default 60)")
    r.add_argument("--resolution", type=int, default=None, help="square render size in pixels (default 256)")
    r.add_argument("--device", default=None, help="cpu (default) or cuda[:N]")
    ex = r.add_mutually_exclusive_group()
    ex.add_argument("--workers", type=int, default=None, help="local worker processes (default 1)")
    ex.add_argument("--executor", choices=["local", "ray"], default=None, help="local (default) or ray")
    r.add_argument("--address", default=None, help="with --executor ray: the cluster's address (default: a local Ray)")
    r.add_argument("--config", metavar="RUN.yaml", help="run settings in YAML (see docs/pipeline.md)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting, e.g. --set render.samples=8 --set simulate.resolution=48")
    r.add_argument("-I", "--include", action="append", default=[], metavar="DIR")
    r.add_argument("--no-progress", action="store_true", help="log lines instead of progress bars")

    e = sub.add_parser("export", help="export a dataset (WebDataset tar shards)")
    e.add_argument("dataset", metavar="DATASET")
    e.add_argument("--webdataset", action="store_true", required=True, help="write WebDataset tar shards")
    e.add_argument("-o", "--output", default=None, help="shard directory (default: DATASET/webdataset)")
    e.add_argument("--shard-size", type=int, default=100, help="scenes per shard (default 100)")

    g = sub.add_parser("gallery", help="write a static HTML gallery of a dataset")
    g.add_argument("dataset", metavar="DATASET")
    g.add_argument("-o", "--output", default=None, help="HTML file (default: DATASET/gallery/index.html)")


def cmd_run(args) -> int:
    from . import build_config, run_dataset
    opts = {"grammar": args.grammar, "count": args.count, "seed": args.seed, "views": args.views,
            "frames": args.frames, "resolution": args.resolution, "device": args.device,
            "workers": args.workers, "executor": args.executor, "address": args.address}
    cfg = build_config(file=args.config, options=opts, sets=args.set)
    summary = run_dataset(cfg, args.output, include=args.include, live=False if args.no_progress else None)
    o = summary["outcomes"]
    missing = cfg["count"] - o["complete"]
    if missing:
        skipped = len(summary["skipped"])
        print(f"tpadsl run: {o['complete']} of {cfg['count']} scenes complete ({skipped} skipped: no simulator of "
              f"their family here; rerun the same command once one is installed)", file=sys.stderr)
    rejected_or_errors = missing - len(summary["skipped"])
    return EXIT_INPUT if rejected_or_errors > 0 or o["errors"] else EXIT_OK


def cmd_export(args) -> int:
    from .export import export_webdataset
    shards = export_webdataset(args.dataset, args.output, shard_size=args.shard_size)
    for s in shards:
        print(s)
    return EXIT_OK


def cmd_gallery(args) -> int:
    from .gallery import write_gallery
    page = write_gallery(args.dataset, args.output)
    print(page)
    return EXIT_OK
