"""Scene-sampling throughput: scenes/s on one core, for the default TPA-Net grammar and a small
3-object, 2-relation grammar (bench/small.tpa).

    python bench/sample_bench.py [--n 10000] [--n-small 10000]

"sample" is the sampler alone (scene dicts in memory); "sample+json" adds the canonical JSON text
each scene file holds. Rates are per CPU-second of this one process (time.process_time), i.e.
per core, which is what the targets ask and what a shared machine's load disturbs least; the
wall-clock rate is printed beside. `tpadsl sample --workers K` scales across cores.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

from tpadsl.workflow import default_grammar
from tpadsl.compiler import compile_file
from tpadsl.sampler import Sampler
from tpadsl.scene import dumps

HERE = Path(__file__).resolve().parent


def bench(path: str, n: int, label: str) -> None:
    t0 = time.perf_counter()
    prog = compile_file(path)
    t_compile = time.perf_counter() - t0
    sampler = Sampler(prog, source=path)
    sampler.sample(seed=0, index=0)  # warm caches
    attempts = Counter()
    c0, w0 = time.process_time(), time.perf_counter()
    for i in range(n):
        attempts[sampler.sample(seed=1, index=i)["attempts"]] += 1
    c_sample, w_sample = time.process_time() - c0, time.perf_counter() - w0
    c0 = time.process_time()
    nbytes = 0
    for i in range(n):
        nbytes += len(dumps(sampler.sample(seed=1, index=i)))
    c_json = time.process_time() - c0
    mean_att = sum(k * v for k, v in attempts.items()) / n
    print(f"{label:>8}: compile {t_compile * 1e3:6.1f} ms | sample {n / c_sample:6.0f} scenes/s per core "
          f"(wall {n / w_sample:6.0f}/s) | sample+json {n / c_json:6.0f}/s per core | "
          f"{nbytes / n / 1024:4.1f} KiB/scene | mean attempts {mean_att:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="scenes of the default grammar")
    ap.add_argument("--n-small", type=int, default=10_000, help="scenes of the small grammar")
    args = ap.parse_args()
    bench(default_grammar(), args.n, "default")
    bench(str(HERE / "small.tpa"), args.n_small, "small")


if __name__ == "__main__":
    main()
