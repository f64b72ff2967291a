"""``--executor ray``: every scene a Ray task running the same stages as the local executor
(:meth:`SceneBuilder.build`), so the output is the same byte for byte for the same seed.

* A task asks for a GPU when the run's device is ``cuda`` (simulation and rendering are its GPU
  stages), else for one CPU.
* A task whose worker dies (killed, out of memory, node lost) is retried up to ``MAX_RETRIES``
  times by Ray; a scene is built in a temporary directory and only a complete one is renamed into
  place, so a retried scene never leaves half a scene behind.
* Each Ray worker process keeps one :class:`SceneBuilder` per (program, settings) between tasks,
  as a local worker does (backends and the captioner load once).
* The dataset directory must be visible to every node (a shared file system); the lock is held
  by the driver, this process.

Without ``--address`` a local Ray is started with ``workers`` CPUs and stopped at the end.
"""

from __future__ import annotations

import hashlib
import json
import logging

from ..errors import TpaError

log = logging.getLogger(__name__)

MAX_RETRIES = 3
_BUILDERS: dict = {}


class RayUnavailableError(TpaError):
    """Ray is not installed or cannot start."""


def _log_to_dataset(path: str) -> None:
    """A Ray worker's ``tpadsl`` messages go to the dataset's run.log, as a local worker's do."""
    import os
    root = logging.getLogger("tpadsl")
    h = logging.FileHandler(os.path.join(path, "run.log"), encoding="utf-8")
    h.setFormatter(logging.Formatter("%(asctime)s %(process)d %(levelname)s %(name)s: %(message)s"))
    root.addHandler(h)
    root.setLevel(logging.INFO)


def _build_remote(ir: dict, source, cfg: dict, path: str, index: int):
    """The body of a Ray task: one scene; returns (outcome, stage events)."""
    from .executor import guarded_build
    from .stages import SceneBuilder
    key = hashlib.sha256(json.dumps([ir.get("hash"), cfg, path], sort_keys=True, default=str).encode()).hexdigest()
    events: list = []
    b = _BUILDERS.get(key)
    if b is None:
        _log_to_dataset(path)
        b = _BUILDERS[key] = SceneBuilder(ir, source, cfg, path)
    b.emit = lambda *e: events.append(e)
    return guarded_build(b, index), events


def _start(cfg: dict):
    try:
        import ray
    except ImportError:
        raise RayUnavailableError("--executor ray needs Ray: pip install 'ray==2.60.0'") from None
    if ray.is_initialized():
        return ray, False
    kw = {"include_dashboard": False, "logging_level": logging.WARNING, "log_to_driver": False,
          "configure_logging": False}
    try:
        if cfg["address"]:
            ray.init(address=cfg["address"], **kw)
        else:
            ray.init(num_cpus=cfg["workers"], **kw)
    except Exception as e:  # noqa: BLE001 - Ray raises many kinds; the user needs the message
        raise RayUnavailableError(f"cannot start Ray{' at ' + cfg['address'] if cfg['address'] else ''}: "
                                  f"{type(e).__name__}: {e}") from None
    return ray, True


def run_ray(ir: dict, source, cfg: dict, path, todo: list, progress):
    """Yield outcomes of ``todo`` built as Ray tasks (in completion order)."""
    if not todo:
        return
    ray, started = _start(cfg)
    try:
        gpu = 1 if str(cfg["device"]).startswith("cuda") else 0
        task = ray.remote(num_cpus=1, num_gpus=gpu, max_retries=MAX_RETRIES)(_build_remote)
        ir_ref, cfg_ref = ray.put(ir), ray.put(cfg)
        pending = {task.remote(ir_ref, source, cfg_ref, str(path), i): i for i in todo}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                index = pending.pop(ref)
                try:
                    outcome, events = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - a task that failed after its retries
                    yield {"index": index, "status": "error", "reason": f"ray task failed: {type(e).__name__}: {e}"}
                    continue
                for ev in events:
                    progress.event(*ev)
                yield outcome
    finally:
        if started:
            ray.shutdown()
