"""What a run shows while it works and when it ends: one progress line per stage (scenes done,
rate, ETA) on a terminal (rich), periodic log lines elsewhere, and a summary table."""

from __future__ import annotations

import logging
import sys
import time
from collections import Counter, defaultdict

from .stages import STAGES

log = logging.getLogger(__name__)


class Progress:
    """Counts stage events ``(stage, index, seconds)`` and scene outcomes; shows them."""

    def __init__(self, total: int, *, stream=None, live: bool | None = None):
        self.total, self.t0 = total, time.perf_counter()
        self.done: dict[str, set] = defaultdict(set)
        self.seconds: Counter = Counter()
        self.calls: Counter = Counter()
        self.outcomes: Counter = Counter()
        self.finished = 0
        self._last_line = 0.0
        stream = stream or sys.stderr
        self.live = stream.isatty() if live is None else live
        self._progress = None
        if self.live and total:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress as RichProgress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)
            self._progress = RichProgress(TextColumn("{task.description:>9}"), BarColumn(), MofNCompleteColumn(),
                                          TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
                                          TimeRemainingColumn(), console=Console(file=stream), transient=False)
            self._tasks = {s: self._progress.add_task(s, total=total, rate="") for s in STAGES}
            self._progress.start()

    def event(self, stage: str, index: int, seconds: float) -> None:
        self.seconds[stage] += seconds
        self.calls[stage] += 1
        new = index not in self.done[stage]
        self.done[stage].add(index)
        if self._progress is not None and new:
            n = len(self.done[stage])
            rate = n / max(time.perf_counter() - self.t0, 1e-9) * 3600
            self._progress.update(self._tasks[stage], completed=n, rate=f"{rate:.1f}/h")

    def outcome(self, out: dict) -> None:
        self.outcomes[out["status"]] += 1
        self.finished += 1
        if out["status"] != "ok":
            log.warning("scene_%06d %s: %s", out["index"], out["status"], out.get("reason", ""))
        if self._progress is None:
            now = time.perf_counter()
            if now - self._last_line >= 2.0 or self.finished == self.total:
                self._last_line = now
                el = now - self.t0
                rate = self.finished / el if el > 0 else 0.0
                eta = (self.total - self.finished) / rate if rate > 0 else float("inf")
                log.info("[%d/%d] %s; %.1f scenes/h, ETA %s", self.finished, self.total,
                         ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items())), rate * 3600,
                         _clock(eta))

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def stage_table(self) -> list[dict]:
        return [{"stage": s, "scenes": len(self.done[s]), "calls": self.calls[s],
                 "seconds": round(self.seconds[s], 3),
                 "mean_s": round(self.seconds[s] / self.calls[s], 3) if self.calls[s] else None} for s in STAGES]


def _clock(s: float) -> str:
    if s == float("inf"):
        return "?"
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def print_summary(summary: dict, stream=None) -> None:
    """The end-of-run table: stages (scenes, seconds, mean), outcomes, checks per model."""
    from rich.console import Console
    from rich.table import Table
    con = Console(file=stream or sys.stderr, width=110)
    t = Table(title=f"tpadsl run: {summary['dataset']}")
    for col in ("stage", "scenes", "calls", "total s", "mean s"):
        t.add_column(col, justify="right" if col != "stage" else "left")
    for r in summary["stages"]:
        t.add_row(r["stage"], str(r["scenes"]), str(r["calls"]), f"{r['seconds']:.1f}",
                  "" if r["mean_s"] is None else f"{r['mean_s']:.2f}")
    con.print(t)
    m = Table(title="checks per dynamic model (attempts passing / attempts verified)")
    for col in ("model", "passed", "verified", "rate"):
        m.add_column(col)
    for model, c in sorted(summary["checks"].items()):
        m.add_row(model, str(c["passed"]), str(c["verified"]), f"{c['rate']:.0%}" if c["verified"] else "-")
    con.print(m)
    o = summary["outcomes"]
    con.print(f"{o['complete']}/{summary['count']} scenes complete; this run: {o['made']} made, "
              f"{o['rejected']} rejected, {o['skipped']} skipped, {o['errors']} errors; "
              f"{summary['seconds']:.1f} s ({summary['scenes_per_hour']:.1f} scenes/h)")
