"""Caption quality over scenes of the default grammar: the independent checks of
tests/caption_check.py (references, structure metadata, spaCy grammar) on every caption.

    .venv/bin/python bench/caption_quality.py                     # 300 scenes x 8 captions, seed 0
    .venv/bin/python bench/caption_quality.py --no-synonyms --show 20
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from caption_check import GrammarCheck, check_references, check_structure  # noqa: E402
from tpadsl.captions import CaptionConfig, Captioner, caption_rng  # noqa: E402
from tpadsl.compiler import compile_file  # noqa: E402
from tpadsl.sampler import Sampler  # noqa: E402


def noun_phrases(c):
    """(start, end, plural) of each noun phrase of a caption, from its mention spans."""
    spans = {}
    for s in c["spans"]:
        if s["kind"] == "mention":
            spans.setdefault((s["start"], s["end"]), []).append(s["object"])
    return [(a, b, len(o) > 1) for (a, b), o in spans.items()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-n", "--captions", type=int, default=8)
    ap.add_argument("--no-synonyms", action="store_true")
    ap.add_argument("--no-filter", action="store_true")
    ap.add_argument("--show", type=int, default=10, help="problems printed per check")
    args = ap.parse_args(argv)
    prog = compile_file(ROOT / "grammar" / "tpa_net.tpa")
    sampler = Sampler(prog)
    scenes = [sampler.sample(seed=args.seed, index=i) for i in range(args.scenes)]
    cap = Captioner(prog.ir, config=CaptionConfig(n=args.captions, synonyms=not args.no_synonyms,
                                                  filter=not args.no_filter))
    t0 = time.perf_counter()
    caps = []
    for a in range(0, len(scenes), 50):
        chunk = scenes[a:a + 50]
        caps += cap.describe_many(chunk, rngs=[caption_rng(s) for s in chunk])
    dt = time.perf_counter() - t0
    flat = [(s, c) for s, cs in zip(scenes, caps) for c in cs]
    short = sum(1 for cs in caps if len(cs) < args.captions)
    print(f"{len(flat)} captions of {len(scenes)} scenes in {dt:.1f} s ({short} scenes with fewer than "
          f"{args.captions})")
    gc = GrammarCheck()
    grammar = gc.check_many([(c["text"], noun_phrases(c)) for _, c in flat])
    results = {"references": [], "structure": [], "grammar": []}
    for (s, c), g in zip(flat, grammar):
        for name, probs in (("references", check_references(s, prog.ir, c)),
                            ("structure", check_structure(s, prog.ir, c)),
                            ("grammar", [f"{p}: {c['text']}" for p in g])):
            if probs:
                results[name].append(probs)
    for name, bad in results.items():
        kinds = collections.Counter(p.split(":")[0].split("'")[0].strip() for ps in bad for p in ps)
        print(f"{name:11s} {len(bad):5d} captions flagged  {dict(kinds.most_common(6))}")
        for ps in bad[: args.show]:
            print("    ", ps[0][:220])
    return 0 if not any(results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
