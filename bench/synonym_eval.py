"""The synonym step on the labelled substitutions of tests/data/synonym_substitutions.jsonl.

A substitution is kept when the synonym step proposes it (the word's intended WordNet sense and
the lemma filters of tpadsl.captions.synonyms, with the default grammar's lexicon senses) and the
Sentence-BERT similarity of the substituted caption to its template reaches the threshold.

    .venv/bin/python bench/synonym_eval.py                 # at the default threshold, and a sweep
    .venv/bin/python bench/synonym_eval.py --list          # also each decision
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tpadsl.captions.filter import DEFAULT_THRESHOLD, FilterSimilarity  # noqa: E402
from tpadsl.captions.model import Lexicon  # noqa: E402
from tpadsl.captions.synonyms import shared_wordnet  # noqa: E402
from tpadsl.compiler import compile_file  # noqa: E402

DATA = ROOT / "tests" / "data" / "synonym_substitutions.jsonl"


def load(path=DATA) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def proposed(rows: list, ir: dict) -> list[bool]:
    """Whether the synonym step proposes each row's replacement for its word."""
    lex = Lexicon(ir)
    labels = lex.word_labels()
    wn = shared_wordnet()
    out = []
    for r in rows:
        # the row's word may say several labels ("ball": a Sphere, an icosphere): a lexicon word
        # is allowed only when it says one of them alone... for each of them
        own = labels.get(r["original"], frozenset())
        exclude = frozenset(w for w, ls in labels.items() if any(not ls <= {lab} for lab in own) or not own)
        cands = wn.candidates(r["original"], r["pos"], sense=lex.senses.get(r["original"]), exclude=exclude)
        out.append(r["replacement"] in {c.lemma for c in cands})
    return out


def rates(rows, prop, sims, threshold):
    kept = [p and s >= threshold for p, s in zip(prop, sims)]
    good = [k for k, r in zip(kept, rows) if r["label"] == "good"]
    bad = [k for k, r in zip(kept, rows) if r["label"] == "bad"]
    return float(np.mean(good)), float(np.mean(bad)), kept


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD)
    ap.add_argument("--list", action="store_true")
    args = ap.parse_args(argv)
    rows = load()
    ir = compile_file(ROOT / "grammar" / "tpa_net.tpa").ir
    prop = proposed(rows, ir)
    sim = FilterSimilarity(threshold=args.threshold)
    sims = sim.similarity([r["template"] for r in rows], [r["paraphrase"] for r in rows]).tolist()
    for name, sel in (("offered (the senses a WordNet step takes)", [r["offered"] for r in rows]),
                      ("all senses", [True] * len(rows))):
        rs = [r for r, k in zip(rows, sel) if k]
        ps = [p for p, k in zip(prop, sel) if k]
        ss = [x for x, k in zip(sims, sel) if k]
        n_good = sum(r["label"] == "good" for r in rs)
        print(f"{name}: {len(rs)} labelled substitutions ({n_good} good, {len(rs) - n_good} bad); proposed: "
              f"{sum(p for p, r in zip(ps, rs) if r['label'] == 'good')} good, "
              f"{sum(p for p, r in zip(ps, rs) if r['label'] == 'bad')} bad")
        for t in sorted({0.0, 0.8, 0.82, 0.84, 0.85, 0.86, 0.88, 0.9, 0.92, args.threshold}):
            g, b, _ = rates(rs, ps, ss, t)
            mark = "  <- threshold" if t == args.threshold else ""
            print(f"  threshold {t:.2f}: keeps {g:6.1%} of good, {b:6.1%} of bad{mark}")
    g, b, kept = rates(rows, prop, sims, args.threshold)
    for k, r, p, s in zip(kept, rows, prop, sims):
        if args.list or (k != (r["label"] == "good")):
            print(f"  {'kept' if k else 'drop'} {r['label']:4s} {'proposed' if p else 'unproposed':10s} {s:.3f} "
                  f"{r['original']} -> {r['replacement']}: {r['paraphrase']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
