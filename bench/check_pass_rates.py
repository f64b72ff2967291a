"""Pass rate of each dynamic model's event checks on the simulated scenes of a dataset, per
simulator family, and the checks that fail most. Make the dataset with checks recorded but not
enforced, so that every sampled scene counts once (no replacement attempts), e.g.:

    .venv/bin/tpadsl run -n 130 -o out/rates --frames 60 --set verify.enforce=false \\
        --set render.enabled=false --set simulate.resolution=32 --set gallery=false
    .venv/bin/python bench/check_pass_rates.py out/rates
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dataset")
    ap.add_argument("--top", type=int, default=15, help="failing checks to list")
    ap.add_argument("--recheck", metavar="GRAMMAR", help="evaluate this grammar's checks (with the current code) "
                    "on the stored simulation results instead of reading the recorded ones")
    args = ap.parse_args(argv)
    recs = [json.loads(p.read_text()) for p in sorted(Path(args.dataset, "scenes").glob("scene_*/record.json"))]
    if args.recheck:
        _recheck(args.dataset, recs, args.recheck)
    rates: dict = defaultdict(lambda: [0, 0])
    fails: Counter = Counter()
    for r in recs:
        ok = all(c["passed"] for c in r["checks"])
        rates[(r["simulator"], r["model"])][0] += ok
        rates[(r["simulator"], r["model"])][1] += 1
        for c in r["checks"]:
            if not c["passed"]:
                fails[(r["model"], r["relation"], c["name"])] += 1
    skipped = len(list(Path(args.dataset, "skipped").glob("*.json")))
    print(f"check_pass_rates: {len(recs)} simulated scenes in {args.dataset} ({skipped} skipped: no simulator)")
    for fam in sorted({k[0] for k in rates}):
        tot = [sum(v[i] for k, v in rates.items() if k[0] == fam) for i in (0, 1)]
        print(f"  family {fam}: {tot[0]}/{tot[1]} scenes pass every check ({tot[0] / tot[1]:.0%})")
        for (f, m), (p, n) in sorted(rates.items()):
            if f == fam:
                print(f"    {m:<7} {p:3d}/{n:<3d} {p / n:6.0%}")
    print("  failing checks (model, relation, check): scenes")
    for (m, rel, name), n in fails.most_common(args.top):
        print(f"    {m}/{rel} {name}: {n}")
    return 0


def _recheck(dataset, recs, grammar) -> None:
    from tpadsl.checks import evaluate_checks
    from tpadsl.simresult import SimResult
    from tpadsl.trajectory import trajectories
    from tpadsl.workflow import load_program
    ir = load_program(grammar).ir
    for r in recs:
        scene = json.loads(Path(dataset, r["paths"]["scene"]).read_text())
        r["checks"] = evaluate_checks(ir, scene, trajectories(SimResult.open(Path(dataset, r["paths"]["sim"])), scene))


if __name__ == "__main__":
    sys.exit(main())
