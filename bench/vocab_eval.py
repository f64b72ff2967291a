"""First-noun accuracy of `tpadsl vocab` on the judged sample tests/data/vocab_judged.tsv.

    .venv/bin/python bench/vocab_eval.py [--list]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tpadsl.captions.vocab import NounFilter, default_metadata_dir, read_metadata  # noqa: E402

DATA = ROOT / "tests" / "data" / "vocab_judged.tsv"


def load(path=DATA) -> list[tuple[int, str, set]]:
    rows = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            fid, name, ok = line.split("\t")
            rows.append((int(fid), name, set(ok.split())))
    return rows


def first_nouns(rows, meta=None) -> list:
    """The vocabulary's first noun (None: no noun) for each judged file id."""
    from tpadsl.captions.vocab import build_vocabulary
    vocab = build_vocabulary(meta or default_metadata_dir(), only=[fid for fid, _, _ in rows])
    return [(vocab.get(f"thingi10k:{fid}") or [None])[0] for fid, _, _ in rows]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true")
    args = ap.parse_args(argv)
    rows = load()
    got = first_nouns(rows)
    right = [(g in ok) or (g is None and "-" in ok) for g, (_, _, ok) in zip(got, rows)]
    for r, g, (fid, name, ok) in zip(right, got, rows):
        if args.list or not r:
            print(f"  {'right' if r else 'WRONG'} {fid}: {name!r} -> {g} (judged: {' '.join(sorted(ok))})")
    print(f"first noun right for {sum(right)} of {len(rows)} judged entries ({sum(right) / len(rows):.0%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
