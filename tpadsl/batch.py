"""Sampling many scenes (optionally in several processes) and replaying one scene file."""

from __future__ import annotations

import json
import multiprocessing as mp
import sys
import time
from collections import Counter
from pathlib import Path

from .compile import Program
from .errors import SampleError, SceneFormatError, TpaError
from .sample import MAX_ATTEMPTS, Sampler
from .scene import dumps, read_scene, scene_filename, write_atomic

CHUNK = 64
_WORKER: dict = {}


def _init_worker(ir: dict, source, output, max_attempts, captions=None):
    prog = Program.from_ir(ir)
    _WORKER["sampler"] = Sampler(prog, source=source, max_attempts=max_attempts)
    _WORKER["output"] = Path(output) if output else None
    _WORKER["captions"] = (prog.ir, prog.hash, captions) if captions is not None else None


def _run_chunk(args):
    seed, indices = args
    sampler, out = _WORKER["sampler"], _WORKER["output"]
    models, failed, texts = Counter(), [], []
    for i in indices:
        try:
            scene = sampler.sample(seed=seed, index=i)
        except SampleError as e:
            failed.append({"index": i, "error": str(e)})
            continue
        models[f"{scene['dynamic']['model']}/{scene['dynamic']['relation']}"] += 1
        text = dumps(scene)
        if out is None:
            texts.append(text)
        else:
            write_atomic(out / scene_filename(i), text)
            if _WORKER.get("captions") is not None:     # scene_NNNNNN.captions.json beside the scene
                from .captions.cli import write_scene_captions
                write_scene_captions(*_WORKER["captions"], scene, out)
    return len(indices) - len(failed), models, failed, texts


def sample_many(program: Program, *, source, seed, start, count, output=None, workers=1, max_attempts=None,
                progress=False, captions=None) -> dict:
    """Sample scenes start .. start+count-1 of ``seed``; write them to ``output`` (a directory) or stdout."""
    max_attempts = max_attempts or MAX_ATTEMPTS
    out = Path(output) if output else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "ir.json", program.to_json())
    chunks = [(seed, list(range(a, min(start + count, a + CHUNK)))) for a in range(start, start + count, CHUNK)]
    models, failed, written = Counter(), [], 0
    t0 = last = time.perf_counter()

    def consume(res):
        nonlocal written, last
        n, m, f, texts = res
        written += n
        models.update(m)
        failed.extend(f)
        for t in texts:
            sys.stdout.write(t)
        now = time.perf_counter()
        if progress and now - last > 1.0:
            last = now
            print(f"  {written + len(failed)}/{count} scenes ({written / (now - t0):.0f}/s)", file=sys.stderr)

    if workers <= 1 or len(chunks) <= 1:
        _init_worker(program.ir, source, output, max_attempts, captions)
        for ch in chunks:
            consume(_run_chunk(ch))
    else:
        ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        with ctx.Pool(workers, initializer=_init_worker, initargs=(program.ir, source, output, max_attempts, captions)) as pool:
            for res in pool.imap(_run_chunk, chunks):
                consume(res)
    failed.sort(key=lambda f: f["index"])
    report = {"format": "tpadsl.samples", "seed": seed, "start": start, "count": count, "written": written,
              "failed": failed, "ir_hash": program.hash, "source": source,
              "models": dict(sorted(models.items())), "seconds": round(time.perf_counter() - t0, 3)}
    if out is not None:
        write_atomic(out / "manifest.json", json.dumps(report, indent=1) + "\n")
    return report


def replay(scene_path, *, ir_path=None, output=None, check=False, include=()) -> int:
    """Re-sample the scene a file records (same IR, seed and index) and write or compare it."""
    scene_path = Path(scene_path)
    scene = read_scene(scene_path)
    prog = replay_program(scene, scene_path, ir_path, include)
    sampler = Sampler(prog, source=scene["ir"]["source"])
    again = dumps(sampler.sample(seed=scene["seed"], index=scene["index"]))
    if check:
        same = again == scene_path.read_text(encoding="utf-8")
        print(f"{scene_path}: {'identical' if same else 'DIFFERENT'}", file=sys.stderr)
        return 0 if same else 1
    if output:
        out = Path(output)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / scene_filename(scene["index"]), again)
    else:
        sys.stdout.write(again)
    return 0


def replay_program(scene, scene_path: Path, ir_path=None, include=()):
    """The Program a scene file was sampled from: ``ir_path``, else the source the scene records,
    else the ir.json beside it; the IR hash must match the scene's."""
    from .cli import load_program
    want = scene["ir"]["hash"]
    tried = []
    cands = [ir_path] if ir_path else [scene["ir"]["source"], str(scene_path.parent / "ir.json")]
    for c in cands:
        if not c or not Path(c).exists():
            tried.append(f"{c} (missing)")
            continue
        try:
            prog = load_program(c, include)
        except TpaError as e:
            tried.append(f"{c} ({e.message})")
            continue
        if prog.hash == want:
            return prog
        tried.append(f"{c} (IR hash {prog.hash[:19]}..., the scene needs {want[:19]}...)")
    raise SceneFormatError(f"{scene_path}: cannot find the grammar this scene was sampled from; tried "
                           + "; ".join(tried), hint="pass it with --ir")
