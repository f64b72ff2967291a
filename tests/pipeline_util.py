"""Shared by the pipeline tests: a tiny run configuration (few frames, small grids, no or tiny
renders) on the default grammar with every scene simulated by MPM, and a checker of a dataset's
directory written from the layout docs/pipeline.md describes (not from the pipeline's code)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GRAMMAR = ROOT / "tests" / "data" / "mpm_only.tpa"
TPADSL = [sys.executable, "-m", "tpadsl.cli"]

TINY = ["--views", "1", "--frames", "10", "--resolution", "24",
        "--set", "simulate.resolution=24", "--set", "captions.synonyms=false", "--set", "captions.n=2",
        "--set", "render.samples=1", "--no-progress"]


def run_args(out, n, *extra):
    return [*TPADSL, "run", str(GRAMMAR), "-I", str(ROOT / "grammar"), "-n", str(n), "-o", str(out), *TINY, *extra]


def run(out, n, *extra, timeout=600):
    return subprocess.run(run_args(out, n, *extra), capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})


def scene_dirs(dataset: Path) -> list[str]:
    return sorted(p.name for p in (dataset / "scenes").iterdir())


def assert_complete_scene(d: Path) -> None:
    """A published scene has its scene file, simulation result, captions and record."""
    for f in ("scene.json", "captions.json", "record.json", "sim/result.json"):
        assert (d / f).is_file(), f"{d}: {f} missing"
    rec = json.loads((d / "record.json").read_text())
    assert rec["name"] == d.name and rec["paths"]["scene"].endswith(f"{d.name}/scene.json")


def assert_no_partial(dataset: Path) -> None:
    """Only complete scenes are visible: every entry of scenes/ is a scene_NNNNNN directory
    with all its files, and no build directory is left in scenes/."""
    for name in scene_dirs(dataset):
        assert name.startswith("scene_") and name[6:].isdigit() and len(name) == 12, name
        assert_complete_scene(dataset / "scenes" / name)


def manifest(dataset: Path) -> list[dict]:
    return [json.loads(line) for line in (dataset / "manifest.jsonl").read_text().splitlines() if line]
