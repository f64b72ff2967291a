"""Trajectories of a simulation result and the trajectory functions of ``verify`` checks.

:func:`trajectories` reduces a :class:`~tpadsl.simresult.SimResult` to, per scene object and
frame, its centroid, bounding box (of a particle object: the 5th..95th percentile of its
particles, so that a few grains left behind do not define its lowest point) and a bounded sample
of its points (particles or mesh vertices, at most 256 a frame) for distances.
:data:`FUNCTIONS` are the functions a check may call (docs/pipeline.md, "Event checks"); each has
a signature of argument types and a result type, which :mod:`tpadsl.compiler.verify` checks at
compile time and :mod:`tpadsl.checks` evaluates.

Types: ``obj`` (an object named by a role), ``num``, ``vec``, ``series`` (a number per frame),
``vseries`` (a vector per frame), ``val`` (a scene value of an object: number or vector).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_POINTS = 256          # points kept per object and frame for distances
PARTICLE_TAIL = 5         # [%] a particle body's box spans the 5th..95th percentile of its particles
CONTACT_TOL = 0.06        # [m] gap counted as contact, at least (a coarser simulation: its cell size)


@dataclass(slots=True)
class Track:
    """One object over the frames: centroid ``c`` (F, 3), box ``lo``/``hi`` (F, 3), points."""

    c: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    pts: list


@dataclass(slots=True)
class Trajectories:
    """Every object's :class:`Track`, the frame times [s] and the floor height."""

    times: np.ndarray
    tracks: dict
    floor: float
    contact_tol: float = CONTACT_TOL

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if len(self.times) else 0.0


def _points_of(state) -> np.ndarray:
    a = getattr(state, "positions", None)
    if a is None:
        a = state.vertices
    return np.asarray(a, dtype=np.float64).reshape(-1, 3)


def _subsample(a: np.ndarray) -> np.ndarray:
    if len(a) <= MAX_POINTS:
        return a
    step = int(np.ceil(len(a) / MAX_POINTS))
    return a[::step]


def trajectories(sim, scene: dict) -> Trajectories:
    """The tracks of the scene's objects in ``sim`` (an object's own entry, else its surface mesh)."""
    ids = [o["id"] for o in scene["objects"]]
    have = {o.id for o in sim.objects}
    source = {i: i if i in have else f"{i}_surface" for i in ids if i in have or f"{i}_surface" in have}
    acc = {i: ([], [], [], []) for i in source}
    for frame in sim.frames():
        for i, key in source.items():
            p = _points_of(frame[key])
            if not len(p) or not np.all(np.isfinite(p)):
                p = np.full((1, 3), np.nan)
            c, lo, hi, pts = acc[i]
            c.append(p.mean(axis=0))
            if hasattr(frame[key], "positions") and len(p) >= 20:
                # a body of particles: its extent without the few grains left behind (a mud or sand
                # object that jumps leaves some particles on the floor; its body still rose)
                lo.append(np.percentile(p, PARTICLE_TAIL, axis=0))
                hi.append(np.percentile(p, 100 - PARTICLE_TAIL, axis=0))
            else:
                lo.append(p.min(axis=0))
                hi.append(p.max(axis=0))
            pts.append(_subsample(p))
    tracks = {i: Track(np.array(c), np.array(lo), np.array(hi), pts) for i, (c, lo, hi, pts) in acc.items()}
    floor = float(scene.get("domain", {}).get("min", [0, 0, 0])[1])
    try:        # a grid simulator keeps objects about a cell apart: contact is a gap within a cell
        tol = max(CONTACT_TOL, float(sim.parameters.get("dx") or 0.0))
    except (TypeError, ValueError):
        tol = CONTACT_TOL
    return Trajectories(times=np.asarray(sim.times, dtype=np.float64), tracks=tracks, floor=floor, contact_tol=tol)


# ---- the functions -------------------------------------------------------------------------


def _vel(tr: Trajectories, a: Track) -> np.ndarray:
    if len(tr.times) < 2:
        return np.zeros_like(a.c)
    return np.gradient(a.c, tr.times, axis=0)


def _height(tr: Trajectories, a: Track) -> np.ndarray:
    """Lowest point above what is beneath: the floor, or the top of an object under it."""
    support = np.full(len(tr.times), tr.floor)
    for b in tr.tracks.values():
        if b is a:
            continue
        overlap = ((b.lo[:, 0] < a.hi[:, 0]) & (a.lo[:, 0] < b.hi[:, 0])
                   & (b.lo[:, 2] < a.hi[:, 2]) & (a.lo[:, 2] < b.hi[:, 2]) & (b.c[:, 1] < a.c[:, 1]))
        support = np.where(overlap, np.maximum(support, b.hi[:, 1]), support)
    return a.lo[:, 1] - support


def _gap(tr: Trajectories, a: Track, b: Track) -> np.ndarray:
    out = np.empty(len(tr.times))
    for k, (p, q) in enumerate(zip(a.pts, b.pts)):
        d = np.sqrt(((p[:, None, :] - q[None, :, :]) ** 2).sum(-1))
        out[k] = d.min()
    return out


def _window(tr, x, t0, t1):
    keep = (tr.times >= t0 - 1e-9) & (tr.times <= t1 + 1e-9)
    return x[keep] if keep.any() else x[-1:]


def _first_time(tr, x):
    hit = np.nonzero(np.asarray(x) > 0)[0]
    return float(tr.times[hit[0]]) if len(hit) else float("inf")


def _horizontal(v):
    v = np.array(v, dtype=np.float64)
    v[..., 1] = 0.0
    return v


def _normalize(v):
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _reduce(f):
    return lambda tr, x: f(np.asarray(x), axis=0)


# name -> (argument types, result type, implementation(trajectories, *args)). "series|vseries"
# accepts either; a reducer maps series -> num and vseries -> vec ("reduce").
FUNCTIONS = {
    "pos": (("obj",), "vseries", lambda tr, a: a.c),
    "vel": (("obj",), "vseries", _vel),
    "disp": (("obj",), "vseries", lambda tr, a: a.c - a.c[0]),
    "speed": (("obj",), "series", lambda tr, a: np.linalg.norm(_vel(tr, a), axis=-1)),
    "travel": (("obj",), "series", lambda tr, a: np.linalg.norm(a.c - a.c[0], axis=-1)),
    "bottom": (("obj",), "series", lambda tr, a: a.lo[:, 1]),
    "top": (("obj",), "series", lambda tr, a: a.hi[:, 1]),
    "rise": (("obj",), "series", lambda tr, a: a.lo[:, 1] - a.lo[0, 1]),
    "height": (("obj",), "series", _height),
    "gap": (("obj", "obj"), "series", _gap),
    "contact": (("obj", "obj"), "series", lambda tr, a, b: (_gap(tr, a, b) <= tr.contact_tol).astype(float)),
    "max": (("series|vseries",), "reduce", _reduce(np.max)),
    "min": (("series|vseries",), "reduce", _reduce(np.min)),
    "mean": (("series|vseries",), "reduce", _reduce(np.mean)),
    "first": (("series|vseries",), "reduce", lambda tr, x: np.asarray(x)[0]),
    "last": (("series|vseries",), "reduce", lambda tr, x: np.asarray(x)[-1]),
    "frac": (("series",), "num", lambda tr, x: float(np.mean(np.asarray(x) > 0))),
    "first_time": (("series",), "num", _first_time),
    "during": (("series|vseries", "num", "num"), "same", _window),
    "after": (("series|vseries", "num"), "same", lambda tr, x, t: _window(tr, x, t, np.inf)),
    "at_least": (("series", "num"), "series", lambda tr, x, v: (np.asarray(x) >= v).astype(float)),
    "at_most": (("series", "num"), "series", lambda tr, x, v: (np.asarray(x) <= v).astype(float)),
    "both": (("series", "series"), "series", lambda tr, x, y: np.minimum(x, y)),
    "dot": (("vec|vseries", "vec|vseries"), "dot", lambda tr, a, b: np.sum(np.asarray(a) * np.asarray(b), axis=-1)),
    "norm": (("vec|vseries",), "norm", lambda tr, v: np.linalg.norm(np.asarray(v, dtype=np.float64), axis=-1)),
    "horizontal": (("vec|vseries",), "same", lambda tr, v: _horizontal(v)),
    "normalize": (("vec|vseries",), "same", lambda tr, v: _normalize(v)),
}

# Scene values of an object a check may read (``sub.size``): the scene's binds.
OBJECT_VALUES = {"position": "vec", "size": "vec", "velocity_direction": "vec", "velocity_value": "num",
                 "velocity": "vec"}

# Names every check may use besides roles and the grammar's constants.
BUILTIN_NAMES = {"T": "num", "contact_tol": "num"}

# The role name that stands for each bystander (a moving object no role names).
BYSTANDER = "bystander"
