"""Scene files: the JSON record of one sampled scene, its schema, reading and writing.

A scene file holds the whole parse tree (every feature's label and value), the dynamic model
(name, variants, relation, roles) with every constraint and its operands' final values, the
simulator family, the seed, index, attempts, IR hash and tool version: enough to replay it.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from importlib import resources
from pathlib import Path

from .version import __version__
from .errors import SceneFormatError

SCENE_FORMAT = "tpadsl.scene"
SCENE_FORMAT_VERSION = 1


def _jsonv(v, is_int=False):
    t = type(v)
    if t is float and not is_int and -math.inf < v < math.inf:
        return v
    if t is tuple:
        if not all(math.isfinite(x) for x in v):
            return [x if math.isfinite(x) else ("inf" if x > 0 else "-inf") for x in v]
        return list(v)
    if is_int:
        return int(v)
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def build_scene(sampler, *, tree, objs, chosen, ctx, seed, index, attempts, reassigned) -> dict:
    """The JSON-ready dict of one scene (called by the sampler)."""
    ir = sampler.ir

    def node_json(n):
        out = {"id": n["id"], "symbol": n["symbol"]}
        o = n.get("_obj")
        if o is not None:
            attrs = {a: {} for a in o.plan.attrs}
            labels, values = o.labels, o.values
            for f in o.plan.features:
                v = values[f.key]
                t = type(v)
                if t is tuple and f.plain:
                    v = list(v) if -math.inf < min(v) and max(v) < math.inf else _jsonv(v)
                elif not (t is str or (t is float and f.plain and -math.inf < v < math.inf)):
                    v = _jsonv(v, f.is_int)
                attrs[f.attr][f.name] = {"label": labels[f.key], "value": v}
            out["attributes"] = attrs
        out["children"] = [node_json(c) for c in n["children"]]
        return out

    objects = []
    env = render = None
    for o in objs:
        tags = o.plan.tags
        if "environment" in tags and env is None:
            env = o.id
        if "render" in tags and render is None:
            render = o.id
        if not o.is_object:
            continue
        b = o.plan.binds
        binds = {name: _jsonv(o.values[key]) for name, key in b.items()}
        rec = {"id": o.id, "symbol": o.symbol,
               "pool": "target" if "target" in tags else ("collision" if "collision" in tags else None),
               "static": o.plan.static, "binds": binds,
               "bind_labels": {name: o.labels[key] for name, key in b.items()}}
        if "velocity_value" in b and "velocity_direction" in b:
            vv, vd = o.values[b["velocity_value"]], o.values[b["velocity_direction"]]
            rec["velocity"] = [vv * vd[0], vv * vd[1], vv * vd[2]]
        objects.append(rec)

    model = chosen["model"]
    roles = chosen["roles"]
    cons = []
    for c in chosen["constraints"]:
        ops = []
        for op in c.ops:
            rec = {"text": op.text, "fixed": op.fixed, "value": _jsonv(op.fn(ctx))}
            if op.role is not None:
                rec["ref"] = {"role": op.role, "object": roles[op.role].id, "feature": op.key}
                if op.comp is not None:
                    rec["ref"]["component"] = op.comp
            ops.append(rec)
        cons.append({"kind": c.kind, "span": c.span, "params": dict(c.params), "operands": ops})

    return {
        "format": SCENE_FORMAT,
        "format_version": SCENE_FORMAT_VERSION,
        "tool_version": __version__,
        "ir": {"hash": sampler.program.hash, "source": sampler.source,
               "grammar": ir["grammar"]["name"], "grammar_version": ir["grammar"]["version"]},
        "seed": seed,
        "index": index,
        "attempts": attempts,
        "domain": {"min": list(sampler.dmin), "max": list(sampler.dmax)},
        "simulator": simulator_family(sampler.sim_rules, objs),
        "environment": env,
        "render": render,
        "objects": objects,
        "dynamic": {"model": model.name, "variants": list(chosen["variants"]), "relation": chosen["relation"],
                    "roles": {k: v.id for k, v in roles.items()}, "constraints": cons},
        "reassigned": reassigned,
        "tree": node_json(tree),
    }


def simulator_family(rules, objs):
    """The first simulator rule that matches (e.g. MPM when any object is fluid)."""
    for r in rules:
        w = r["when"]
        if w is None:
            return r["family"]
        keys, labels = w["features"], set(w["labels"])
        hits = [o.labels[keys[o.symbol]] in labels for o in objs if o.symbol in keys]
        if (w["quant"] == "any" and any(hits)) or (w["quant"] == "all" and hits and all(hits)):
            return r["family"]
    return None


# ---- files --------------------------------------------------------------------------------------
def dumps(scene: dict) -> str:
    """The canonical text of a scene file (what replay reproduces byte for byte)."""
    return json.dumps(scene, ensure_ascii=False, allow_nan=False, separators=(",", ":")) + "\n"


def scene_filename(index: int) -> str:
    return f"scene_{index:06d}.json"


def write_atomic(path: Path, text: str) -> None:
    """Write a file so that readers never see half of it."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def load_schema() -> dict:
    return json.loads(resources.files("tpadsl.schemas").joinpath("scene.schema.json").read_text("utf-8"))


_VALIDATOR = None


def validate(scene: dict, *, source: str = "<scene>") -> None:
    """Raise :class:`SceneFormatError` when a scene does not match the schema."""
    global _VALIDATOR
    import jsonschema
    if _VALIDATOR is None:
        _VALIDATOR = jsonschema.Draft202012Validator(load_schema())
    errs = sorted(_VALIDATOR.iter_errors(scene), key=lambda e: list(e.path))
    if errs:
        e = errs[0]
        where = "/".join(str(p) for p in e.path) or "(top)"
        raise SceneFormatError(f"{source}: invalid scene at {where}: {e.message}")


def read_scene(path) -> dict:
    """Read and validate a scene file."""
    from .jsonfile import read_json
    p = Path(path)
    data = read_json(p, what="scene file")
    if not isinstance(data, dict) or data.get("format") != SCENE_FORMAT:
        raise SceneFormatError(f"{p}: not a tpadsl scene file")
    validate(data, source=str(p))
    return data


def _find_node(tree: dict, node_id) -> dict | None:
    stack = [tree]
    while node_id is not None and stack:
        n = stack.pop()
        if n.get("id") == node_id:
            return n
        stack.extend(n.get("children", ()))
    return None


def render_output(scene: dict) -> dict:
    """Render settings the grammar gave the scene's Render node in an ``Output`` attribute
    (features ``views``, ``resolution`` [px], ``samples``, ``engine``), those present only."""
    render = _find_node(scene.get("tree") or {}, scene.get("render"))
    features = ((render or {}).get("attributes") or {}).get("Output") or {}
    out = {}
    for key, kind in (("views", int), ("resolution", int), ("samples", int), ("engine", str)):
        f = features.get(key)
        if f is None or f.get("value") is None:
            continue
        try:
            out[key] = kind(f["value"])
        except (TypeError, ValueError):
            raise SceneFormatError(f"Render.Output.{key}: expected {kind.__name__}, got {f['value']!r}") from None
    return out
