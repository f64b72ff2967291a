"""`tpadsl sample -n N -o D`: seconds from start to the first scene file and the process's
resident memory after 1, 1000 and 3000 files, for N = 1,000 and N = 1,000,000,000 side by side
(the same start-up: interpreter, compiling the default grammar). Memory must not depend on N."""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GRAMMAR = Path(__file__).resolve().parent.parent / "grammar" / "tpa_net.tpa"
MARKS = (1, 1000, 3000)


def _rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def run(n: int) -> None:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        p = subprocess.Popen([sys.executable, "-m", "tpadsl.cli", "sample", str(GRAMMAR), "-n", str(n), "-o", d,
                              "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        seen, out = 0, []
        for mark in MARKS:
            while seen < mark and p.poll() is None:
                seen = sum(1 for _ in Path(d).glob("scene_*.json"))
                time.sleep(0.005)
            if p.poll() is not None:
                break
            out.append(f"{mark} files at {time.perf_counter() - t0:5.2f} s, RSS {_rss_mib(p.pid):5.1f} MiB")
        p.send_signal(signal.SIGKILL)
        p.wait()
    print(f"-n {n:>13,}: " + "; ".join(out))


if __name__ == "__main__":
    for n in (1000 * 3 + 500, 1_000_000_000):
        run(n)
