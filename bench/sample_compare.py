"""Sampling speed of this tree beside another (e.g. before a change), in one run: each tree samples
the default grammar and bench/small.tpa in its own process, alternately, ``--rounds`` times.

    git worktree add --detach /tmp/base COMMIT
    python bench/sample_compare.py --baseline /tmp/base [--n 4000] [--rounds 2]

Rates are scenes per CPU-second of the sampling process (per core); attempts per scene are shown
as mean and max. Each tree is imported from its own directory (before or after the module split).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r'''
import sys, time
root = sys.argv[1]
sys.path.insert(0, root)
import importlib.util
if importlib.util.find_spec("tpadsl.compile") is not None:
    from tpadsl.compile import compile_file
    from tpadsl.sample import Sampler
else:
    from tpadsl.compiler import compile_file
    from tpadsl.sampler import Sampler
for path, n in ((root + "/grammar/tpa_net.tpa", int(sys.argv[2])), (root + "/bench/small.tpa", int(sys.argv[3]))):
    s = Sampler(compile_file(path), source=path)
    s.sample(seed=0, index=0)
    att = []
    c0 = time.process_time()
    for i in range(n):
        att.append(s.sample(seed=1, index=i)["attempts"])
    dt = time.process_time() - c0
    print(f"{path.split('/')[-1]:>12}: {n / dt:6.0f} scenes/s per core | attempts mean {sum(att) / n:.2f}, max {max(att)}")
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="the other tree's root directory")
    ap.add_argument("--n", type=int, default=4000, help="scenes of the default grammar per round")
    ap.add_argument("--n-small", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args(argv)
    trees = [("baseline", Path(a.baseline).resolve()), ("this tree", HERE.parent)]
    for r in range(a.rounds):
        for name, root in trees:
            out = subprocess.run([sys.executable, "-c", CHILD, str(root), str(a.n), str(a.n_small)],
                                 capture_output=True, text=True, cwd=root)
            if out.returncode != 0:
                print(f"{name} ({root}) failed:\n{out.stderr}", file=sys.stderr)
                return 1
            for line in out.stdout.splitlines():
                print(f"round {r + 1} {name:>9} {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
