"""Parse time against input size: the default grammar repeated k times (valid text, linear work
expected), and the pathological inputs of issue 16 (a sum of 500,000 terms, 100,000 nested
parentheses, a 5 MB token), which must be refused at once. Prints seconds and us per KiB."""

from __future__ import annotations

import time
from pathlib import Path

from tpadsl.errors import TpaError
from tpadsl.parser import parse

ROOT = Path(__file__).resolve().parent.parent
TPA_NET = (ROOT / "grammar" / "tpa_net.tpa").read_text(encoding="utf-8")


def _time(text: str) -> tuple[float, str]:
    t0 = time.perf_counter()
    try:
        parse(text, filename="bench.tpa")
        what = "ok"
    except TpaError as e:
        what = e.message[:50]
    return time.perf_counter() - t0, what


def main() -> None:
    parse(TPA_NET, filename="warm.tpa")
    print("valid text (the default grammar repeated k times):")
    for k in (1, 2, 4, 8, 16):
        text = TPA_NET * k
        dt, what = _time(text)
        print(f"  k={k:2d}: {len(text) / 1024:7.0f} KiB  {dt:6.3f} s  {dt * 1e6 / (len(text) / 1024):6.0f} us/KiB  {what}")
    print("pathological inputs:")
    cases = {"sum of 500,000 terms": "const x = " + "+".join(["1"] * 500_000) + "\n",
             "100,000 nested parentheses": "const x = " + "(" * 100_000 + "1" + ")" * 100_000 + "\n",
             "100,000 nested minus signs": "const x = " + "-" * 100_000 + "1\n",
             "one 5 MB token": "const x = 1 " + "a" * 5_000_000 + "\n"}
    for name, text in cases.items():
        dt, what = _time(text)
        print(f"  {name:28s} {len(text) / 1024:7.0f} KiB  {dt:6.3f} s  {what}")


if __name__ == "__main__":
    main()
