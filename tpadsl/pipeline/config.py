"""The run configuration of ``tpadsl run``: defaults, then a YAML file (``--config``), then the
command line's options, then ``--set key=value`` overrides (dotted keys, YAML values).

:func:`identity` is the part that decides what a dataset's scenes are (seed, settings of every
stage); a rerun on an existing dataset must match it. Count, workers, executor and address only
decide how many scenes and how they are made, so they may change between runs.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

from ..errors import TpaError


class ConfigError(TpaError):
    """A run configuration (file, option or ``--set``) is invalid."""


DEFAULTS: dict[str, Any] = {
    "grammar": None,            # .tpa or IR .json (None: the embedded default)
    "count": 4,
    "seed": 0,
    "frames": 60,               # simulated frames per scene (the clip), at the scene's fps
    "views": 4,
    "resolution": 256,          # square renders [px]
    "device": "cpu",
    "workers": 1,
    "executor": "local",        # local | ray
    "address": None,            # a Ray cluster's address (None: start a local Ray)
    "gallery": True,            # write gallery/index.html at the end of the run
    "sample": {"max_attempts": None},
    "simulate": {"backend": None, "options": {}},
    "verify": {"enabled": True, "enforce": True, "attempts": 4},   # enforce false: record, never reject
    "captions": {"n": 4, "synonyms": True, "filter": False, "threshold": 0.85},
    "render": {"enabled": True, "backend": None, "engine": None, "samples": 4, "frame_step": 1,
               "timeout_s": 1800.0},
}

# Keys that only say how many scenes are made and where: not part of a dataset's identity.
_NOT_IDENTITY = ("count", "workers", "executor", "address", "grammar", "gallery")


def _merge(base: dict, over: dict, where: str) -> None:
    for k, v in over.items():
        if k not in base:
            raise ConfigError(f"{where}: unknown setting '{k}'",
                              hint="known: " + ", ".join(sorted(base)))
        if isinstance(base[k], dict) and k != "options":
            if not isinstance(v, dict):
                raise ConfigError(f"{where}: '{k}' must be a mapping, got {v!r}")
            _merge(base[k], v, f"{where}: {k}")
        else:
            base[k] = v


def load_yaml(path) -> dict:
    import yaml
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"cannot read run config {p}: {e.strerror or e}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{p}: not valid YAML: {e}") from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{p}: a run config is a mapping of settings, got {type(doc).__name__}")
    return doc


def parse_set(pairs) -> dict:
    """``["a.b=1", ...]`` as a nested dict (values read as YAML: numbers, booleans, lists)."""
    import yaml
    out: dict = {}
    for kv in pairs:
        key, eq, value = kv.partition("=")
        if not eq or not key or any(not p for p in key.split(".")):
            raise ConfigError(f"--set needs KEY=VALUE (KEY may be dotted, e.g. render.samples=8), got {kv!r}")
        try:
            v = yaml.safe_load(value) if value else ""
        except yaml.YAMLError:
            v = value
        d = out
        *parents, last = key.split(".")
        for p in parents:
            d = d.setdefault(p, {})
            if not isinstance(d, dict):
                raise ConfigError(f"--set {kv!r}: '{p}' is set twice")
        if parents[:1] == ["simulate"] and len(parents) == 1 and last not in ("backend", "options"):
            d = d.setdefault("options", {})      # simulate.resolution=48 means a backend option
        d[last] = v
    return out


def build_config(*, file=None, options: dict | None = None, sets=()) -> dict:
    """Defaults < ``file`` (YAML) < ``options`` (the command line's, ``None`` values left out)
    < ``sets``. Raises :class:`ConfigError` on unknown keys and invalid values."""
    cfg = copy.deepcopy(DEFAULTS)
    if file:
        _merge(cfg, load_yaml(file), str(file))
    _merge(cfg, {k: v for k, v in (options or {}).items() if v is not None}, "command line")
    _merge(cfg, parse_set(sets), "--set")
    check(cfg)
    return cfg


def _int(cfg, key, lo, hi=None):
    v = cfg
    for p in key.split("."):
        v = v[p]
    if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
        span = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ConfigError(f"setting {key} must be a whole number {span}, got {v!r}")


def check(cfg: dict) -> None:
    _int(cfg, "count", 0)
    _int(cfg, "seed", 0, 2**63 - 1)
    _int(cfg, "frames", 2, 100000)
    _int(cfg, "views", 1, 64)
    _int(cfg, "resolution", 8, 8192)
    _int(cfg, "workers", 1, 1024)
    _int(cfg, "verify.attempts", 1, 1000)
    _int(cfg, "captions.n", 1, 1000)
    _int(cfg, "render.frame_step", 1, 100000)
    if cfg["executor"] not in ("local", "ray"):
        raise ConfigError(f"setting executor must be 'local' or 'ray', got {cfg['executor']!r}")
    if cfg["address"] is not None and cfg["executor"] != "ray":
        raise ConfigError("--address needs --executor ray")
    if not isinstance(cfg["simulate"]["options"], dict):
        raise ConfigError("setting simulate.options must be a mapping of backend options")
    from ..backends import BackendError, device_type
    try:
        device_type(str(cfg["device"]))
    except BackendError as e:
        raise ConfigError(f"setting device: {e.message}") from None


def identity(cfg: dict, ir_hash: str) -> dict:
    """What decides a dataset's content: the IR and every setting but count/workers/executor."""
    ident = {k: v for k, v in cfg.items() if k not in _NOT_IDENTITY}
    ident["ir_hash"] = ir_hash
    return ident


def identity_hash(ident: dict) -> str:
    return "sha256:" + hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()


def derived_seed(seed: int, index: int, attempt: int) -> int:
    """The sampling seed of ``attempt`` at scene ``index``: the dataset seed first, then seeds
    derived from (seed, index, attempt), so that every attempt is replayable on its own."""
    if attempt == 0:
        return seed
    h = hashlib.sha256(f"tpadsl.attempt:{seed}:{index}:{attempt}".encode()).digest()
    return int.from_bytes(h[:4], "big") & 0x7FFFFFFF    # < 2**31: renderers take 32-bit seeds
