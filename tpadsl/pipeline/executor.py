"""Executors: who runs :meth:`SceneBuilder.build` for each scene index.

* ``local``: in this process (``workers`` 1) or a pool of forked worker processes, each with its own
  :class:`~tpadsl.pipeline.stages.SceneBuilder`; stage events come back through a queue.
* ``ray``: :mod:`tpadsl.pipeline.ray_executor`.

Every executor yields one outcome per index (``{"index", "status", ...}``); a scene that raises is
reported as ``status: error`` (not recorded, so the next run makes it again) and the others go on.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import queue
import sys
import threading
import traceback

from ..errors import TpaError
from .stages import SceneBuilder

log = logging.getLogger(__name__)

_W: dict = {}


def guarded_build(builder: SceneBuilder, index: int) -> dict:
    """``builder.build(index)``; an exception becomes an ``error`` outcome naming it."""
    try:
        return builder.build(index)
    except TpaError as e:
        return {"index": index, "status": "error", "reason": e.message}
    except Exception as e:  # noqa: BLE001 - one scene's bug must not stop the others
        log.debug("%s", traceback.format_exc())
        return {"index": index, "status": "error", "reason": f"internal error: {type(e).__name__}: {e}"}


def _die_with_parent() -> None:
    """Linux: this worker gets SIGKILL when the run that forked it dies (a ``kill -9`` of the run
    stops its workers too, instead of leaving them building scenes)."""
    try:
        import ctypes
        import signal
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))     # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _init(ir, source, cfg, path, events):
    _die_with_parent()
    # Workers log to the dataset's run.log only (the parent shows progress on the terminal).
    root = logging.getLogger("tpadsl")
    for h in list(root.handlers):
        if not isinstance(h, logging.FileHandler):
            root.removeHandler(h)
    _W["builder"] = SceneBuilder(ir, source, cfg, path, emit=lambda *e: events.put(e))


def _work(index):
    return guarded_build(_W["builder"], index)


def run_local(ir: dict, source, cfg: dict, path, todo: list, progress):
    """Yield outcomes of ``todo`` built locally with ``cfg['workers']`` processes."""
    if cfg["workers"] <= 1 or len(todo) <= 1:
        builder = SceneBuilder(ir, source, cfg, path, emit=progress.event)
        try:
            for i in todo:
                yield guarded_build(builder, i)
        finally:
            builder.close()
        return
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    events = ctx.Queue()
    stop = threading.Event()

    def pump():
        while not stop.is_set() or not events.empty():
            try:
                progress.event(*events.get(timeout=0.2))
            except queue.Empty:
                continue
            except (EOFError, OSError):
                return

    with ctx.Pool(min(cfg["workers"], len(todo)), initializer=_init,
                  initargs=(ir, source, cfg, str(path), events), maxtasksperchild=None) as pool:
        th = threading.Thread(target=pump, daemon=True)
        th.start()
        try:
            yield from pool.imap_unordered(_work, todo)
        finally:
            stop.set()
            th.join(timeout=5)
