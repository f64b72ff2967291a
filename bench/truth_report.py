"""How true the sampled scenes are to their labels (issue 11): samples N fresh scenes of a grammar
(default: the embedded TPA-Net grammar) and prints, per kind of violation found by the in-repo
checker ``tests/truth_check.py``, how many were found and in how many scenes; then the attempts
per scene (mean, max) and how many label values the checker could not bound.

    python bench/truth_report.py [--n 2000] [--seed 0] [--grammar FILE] [--examples 3]

A baseline tree (before the module split) is reported with its own code:
``PYTHONPATH=OLD_TREE python bench/truth_report.py --grammar OLD_TREE/grammar/tpa_net.tpa``.

Exit status 0 when no violation was found, 1 otherwise (so it can gate a run).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from truth_check import truth_check  # noqa: E402

CATEGORIES = ("label", "position", "sunk", "floating", "relation", "role", "static", "bystander")


def _old_layout() -> bool:
    """Whether the tpadsl imported is from before the module split (to report a baseline tree)."""
    import importlib.util
    return importlib.util.find_spec("tpadsl.compile") is not None


def _load(grammar):
    if _old_layout():
        from tpadsl.compile import compile_file
        return compile_file(grammar)
    from tpadsl.workflow import load_program
    return load_program(grammar)


def _sampler(program, grammar):
    if _old_layout():
        from tpadsl.sample import Sampler
    else:
        from tpadsl.sampler import Sampler
    return Sampler(program, source=grammar)


def _default_grammar():
    if _old_layout():
        return str(HERE.parent / "grammar" / "tpa_net.tpa")
    from tpadsl.workflow import default_grammar
    return default_grammar()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grammar", default=None)
    ap.add_argument("--examples", type=int, default=2, help="example messages printed per kind")
    a = ap.parse_args(argv)
    grammar = a.grammar or _default_grammar()
    program = _load(grammar)
    sampler = _sampler(program, grammar)
    found, scenes_with, examples, checked = Counter(), Counter(), {}, Counter()
    attempts, failed, unchecked = [], 0, 0
    t0 = time.perf_counter()
    for i in range(a.n):
        try:
            scene = sampler.sample(seed=a.seed, index=i)
        except Exception as e:  # a scene the sampler could not make is reported, not hidden
            failed += 1
            examples.setdefault("sample failure", []).append(f"scene {i}: {e}")
            continue
        attempts.append(scene["attempts"])
        v, u = truth_check(scene, program.ir, checked)
        unchecked += u
        for cat in {c for c, _ in v}:
            scenes_with[cat] += 1
        for cat, msg in v:
            found[cat] += 1
            if len(examples.setdefault(cat, [])) < a.examples:
                examples[cat].append(f"scene {i}: {msg}")
    dt = time.perf_counter() - t0
    print(f"truth report: {a.n} scenes of {grammar} (seed {a.seed}), {dt:.1f} s")
    for cat in CATEGORIES:
        print(f"  {cat:<10} {found[cat]:6d} violations in {scenes_with[cat]:5d} scenes  ({checked[cat]:6d} checked)")
    n_ok = len(attempts)
    if n_ok:
        print(f"  attempts per scene: mean {sum(attempts) / n_ok:.2f}, max {max(attempts)}")
    print(f"  scenes the sampler failed: {failed}; label values not checkable: {unchecked}")
    for cat, msgs in examples.items():
        for m in msgs[:a.examples]:
            print(f"    [{cat}] {m}")
    return 0 if not found and not failed else 1


if __name__ == "__main__":
    sys.exit(main())
