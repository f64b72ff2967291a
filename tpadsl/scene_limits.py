"""Physical bounds of a scene file, checked when it is read (after the schema).

The schema makes every number finite and at most 1e15 in magnitude; this adds what a schema cannot
say well: positions and domain corners within ``MAX_COORDINATE`` [m], sizes positive and at most
``MAX_SIZE`` [m], velocities at most ``MAX_SPEED`` [m/s], ``total_frames`` in [1, MAX_TOTAL_FRAMES]
and ``fps`` in (0, MAX_FPS] wherever a node's attributes hold them, a parse tree of at most
``MAX_SCENE_OBJECTS`` nodes. A scene outside these bounds cannot be simulated or rendered sensibly,
so it is refused with the offending path instead of giving a garbage result.
"""

from __future__ import annotations

from .errors import SceneFormatError
from .limits import (MAX_ABS_VALUE, MAX_COORDINATE, MAX_FPS, MAX_SCENE_OBJECTS, MAX_SIZE, MAX_SPEED, MAX_TOTAL_FRAMES)


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _bad(source: str, where: str, msg: str):
    raise SceneFormatError(f"{source}: invalid scene at {where}: {msg}")


def _vec(v, source, where, lo, hi, what, *, positive=False):
    vals = v if isinstance(v, list) else [v]
    for x in vals:
        if not _num(x):
            continue            # "inf" bounds and strings are the schema's business
        if (positive and not x > 0) or not lo <= x <= hi:
            rng = f"must be positive and at most {hi:g}" if positive else f"is outside [{lo:g}, {hi:g}]"
            _bad(source, where, f"{what} {x!r} {rng}")


def check_scene_bounds(scene: dict, *, source: str = "<scene>") -> None:
    """Raise :class:`SceneFormatError` when a (schema-valid) scene holds physically absurd values."""
    dom = scene["domain"]
    for k in ("min", "max"):
        _vec(dom[k], source, f"domain/{k}", -MAX_COORDINATE, MAX_COORDINATE, "coordinate")
    if any(a > b for a, b in zip(dom["min"], dom["max"])):
        _bad(source, "domain", f"min {dom['min']} is not below max {dom['max']}")
    for i, o in enumerate(scene["objects"]):
        b = o["binds"]
        _vec(b["position"], source, f"objects/{i}/binds/position", -MAX_COORDINATE, MAX_COORDINATE, "coordinate")
        _vec(b["size"], source, f"objects/{i}/binds/size", 0, MAX_SIZE, "size", positive=True)
        if "velocity" in o:
            _vec(o["velocity"], source, f"objects/{i}/velocity", -MAX_SPEED, MAX_SPEED, "velocity")
        if "velocity_value" in b:
            _vec(b["velocity_value"], source, f"objects/{i}/binds/velocity_value", -MAX_SPEED, MAX_SPEED, "speed")
    _check_tree(scene["tree"], source)


def _check_tree(tree: dict, source: str) -> None:
    todo, seen = [(tree, "tree")], 0
    while todo:
        node, where = todo.pop()
        seen += 1
        if seen > MAX_SCENE_OBJECTS:
            _bad(source, "tree", f"more than {MAX_SCENE_OBJECTS} nodes")
        for attr, feats in (node.get("attributes") or {}).items():
            for name, f in feats.items():
                v, at = f["value"], f"{where}/attributes/{attr}/{name}/value"
                _vec(v, source, at, -MAX_ABS_VALUE, MAX_ABS_VALUE, f"{attr}.{name}")   # the schema's bound
                if name == "total_frames":
                    if not (_num(v) and v == int(v) and 1 <= v <= MAX_TOTAL_FRAMES):
                        _bad(source, at, f"{attr}.total_frames must be an integer in [1, {MAX_TOTAL_FRAMES}], "
                                         f"got {v!r}")
                elif name == "fps":
                    _vec(v, source, at, 0, MAX_FPS, f"{attr}.fps", positive=True)
                elif name == "size":
                    _vec(v, source, at, 0, MAX_SIZE, f"{attr}.size", positive=True)
        todo += [(c, f"{where}/children/{i}") for i, c in enumerate(node["children"])]
