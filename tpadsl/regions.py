"""Regions: where a label's values can lie.

A label's value distribution has a support; after constraints move a value, the value gets the
label whose support contains it (or the nearest one). Regions are computed by interval
arithmetic over the label's expression (see :func:`tpadsl.closures.build_region`).

Kinds: :class:`Interval` (scalars), :class:`Box` (vectors, componentwise), :class:`Dirs` (unit
directions within an angle band of an axis), :class:`Values` (a finite set, e.g. strings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

INF = math.inf
TOL = 1e-9


@dataclass(frozen=True, slots=True)
class Interval:
    lo: float
    hi: float

    def contains(self, v, tol=TOL) -> bool:
        s = tol * max(1.0, abs(v))
        return self.lo - s <= v <= self.hi + s

    def distance(self, v) -> float:
        if v < self.lo:
            return self.lo - v
        if v > self.hi:
            return v - self.hi
        return 0.0


@dataclass(frozen=True, slots=True)
class Box:
    ivs: tuple  # three Intervals

    def contains(self, v, tol=TOL) -> bool:
        a, b, c = self.ivs
        return a.contains(v[0], tol) and b.contains(v[1], tol) and c.contains(v[2], tol)

    def distance(self, v) -> float:
        return math.sqrt(sum(iv.distance(x) ** 2 for iv, x in zip(self.ivs, v)))


@dataclass(frozen=True, slots=True)
class Dirs:
    """Unit vectors whose angle to ``axis`` is in [a0, a1] (or to ±axis when ``double``)."""

    axis: tuple | None  # None: any direction
    a0: float
    a1: float
    double: bool = False

    def _angle(self, v) -> float:
        n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if self.axis is None or n == 0.0:
            return 0.0 if n else math.nan
        ax = self.axis
        na = math.sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2])
        c = (v[0] * ax[0] + v[1] * ax[1] + v[2] * ax[2]) / (n * na)
        t = math.acos(max(-1.0, min(1.0, c)))
        return min(t, math.pi - t) if self.double else t

    def contains(self, v, tol=1e-7) -> bool:
        t = self._angle(v)
        return self.a0 - tol <= t <= self.a1 + tol

    def distance(self, v) -> float:
        t = self._angle(v)
        if math.isnan(t):
            return INF
        return max(0.0, self.a0 - t, t - self.a1)


@dataclass(frozen=True, slots=True)
class Values:
    items: frozenset

    def contains(self, v, tol=TOL) -> bool:
        return v in self.items

    def distance(self, v) -> float:
        return 0.0 if v in self.items else INF


EVERYTHING = Interval(-INF, INF)


def point(v):
    if isinstance(v, str):
        return Values(frozenset((v,)))
    if isinstance(v, tuple):
        return Box(tuple(Interval(x, x) for x in v))
    return Interval(v, v)


def interval(lo, hi):
    return Interval(lo, hi)


def lo(r) -> float:
    return r.lo if isinstance(r, Interval) else -INF


def hi(r) -> float:
    return r.hi if isinstance(r, Interval) else INF


def box(items):
    ivs = tuple(it if isinstance(it, Interval) else EVERYTHING for it in items)
    return Box(ivs)


def _point_value(r):
    if isinstance(r, Interval) and r.lo == r.hi:
        return r.lo
    if isinstance(r, Box) and all(iv.lo == iv.hi for iv in r.ivs):
        return tuple(iv.lo for iv in r.ivs)
    return None


def directions(axis_region, a0, a1, double=False):
    axis = _point_value(axis_region) if axis_region is not None else None
    if axis_region is not None and axis is None:
        return Dirs(None, 0.0, math.pi)
    return Dirs(axis, a0, a1, double)


def union(regions):
    if all(isinstance(r, Values) for r in regions):
        return Values(frozenset().union(*[r.items for r in regions]))
    return hull(regions)


def hull(regions):
    regions = list(regions)
    if not regions:
        return EVERYTHING
    if all(isinstance(r, Interval) for r in regions):
        return Interval(min(r.lo for r in regions), max(r.hi for r in regions))
    if all(isinstance(r, Box) for r in regions):
        return Box(tuple(hull([r.ivs[i] for r in regions]) for i in range(3)))
    if all(isinstance(r, Values) for r in regions):
        return union(regions)
    return None  # no useful hull (e.g. directions)


# ---- interval arithmetic ------------------------------------------------------------------------
def _iv(op, a: Interval, b: Interval) -> Interval:
    if op == "+":
        return Interval(a.lo + b.lo, a.hi + b.hi)
    if op == "-":
        return Interval(a.lo - b.hi, a.hi - b.lo)
    if op == "*":
        ps = [x * y for x in (a.lo, a.hi) for y in (b.lo, b.hi) if not (math.isinf(x) and y == 0)
              and not (math.isinf(y) and x == 0)]
        return Interval(min(ps, default=0.0), max(ps, default=0.0))
    if op == "/":
        if b.lo <= 0.0 <= b.hi:
            return EVERYTHING
        return _iv("*", a, Interval(1.0 / b.hi, 1.0 / b.lo))
    if op == "+-":  # a ± b: the union of a + b and a - b
        m = max(abs(b.lo), abs(b.hi))
        return Interval(a.lo - m, a.hi + m)
    raise ValueError(op)


def arith(op, a, b):
    """The region of ``a op b``; vectors componentwise, scalars broadcast."""
    if isinstance(a, Interval) and isinstance(b, Interval):
        return _iv(op, a, b)
    if isinstance(a, (Box, Interval)) and isinstance(b, (Box, Interval)):
        ai = a.ivs if isinstance(a, Box) else (a, a, a)
        bi = b.ivs if isinstance(b, Box) else (b, b, b)
        return Box(tuple(_iv(op, x, y) for x, y in zip(ai, bi)))
    if isinstance(a, Dirs) or isinstance(b, Dirs):
        pa, pb = _point_value(a) if not isinstance(a, Dirs) else None, _point_value(b) if not isinstance(b, Dirs) else None
        return Box((EVERYTHING,) * 3) if pa is None and pb is None else Box((EVERYTHING,) * 3)
    return EVERYTHING


def neg(a):
    if isinstance(a, Interval):
        return Interval(-a.hi, -a.lo)
    if isinstance(a, Box):
        return Box(tuple(Interval(-iv.hi, -iv.lo) for iv in a.ivs))
    if isinstance(a, Dirs):
        ax = None if a.axis is None else tuple(-x for x in a.axis)
        return Dirs(ax, a.a0, a.a1, a.double)
    return a


def component(a, i: int):
    if isinstance(a, Box):
        return a.ivs[i]
    if isinstance(a, Dirs):
        return Interval(-1.0, 1.0)
    return EVERYTHING
