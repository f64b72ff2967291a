"""The function and distribution registry of the expression language.

Each entry declares its signature (argument types -> result type), whether it draws random
numbers, its implementation, and how to bound its values (its *support*, a
:mod:`tpadsl.regions` region) so that a value can be given back the label it falls in. Adding a
distribution is adding an entry here; the compiler and the sampler read only this table.

Types: ``real`` (a float, SI units), ``vec3`` (a 3-tuple of floats), ``str``.
Directions are ``vec3`` values of unit length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Callable

from . import regions as R

_STD_NORMAL = NormalDist()
TAU = 2.0 * math.pi


@dataclass(frozen=True, slots=True, kw_only=True)
class Function:
    """One entry of the registry."""

    name: str
    params: tuple[str, ...]  # argument types; "*" suffix marks a variadic last parameter
    result: str  # result type, or "same" for the type of the (variadic) arguments
    random: bool
    impl: Callable  # impl(draw, *args) for random ones (draw() -> U[0,1)), impl(*args) otherwise
    support: Callable | None = None  # support(*arg_regions) -> region
    doc: str = ""
    check: Callable | None = None  # check(*const_args) -> error message or None
    arities: tuple[int, ...] = ()  # the accepted argument counts, when `params` alone can't say

    def arity_ok(self, n: int) -> bool:
        if self.arities:
            return n in self.arities
        if self.params and self.params[-1].endswith("*"):
            return n >= len(self.params) - 1 + 1
        return n == len(self.params)

    def param_type(self, i: int) -> str:
        if self.params and self.params[-1].endswith("*") and i >= len(self.params) - 1:
            return self.params[-1][:-1]
        return self.params[i]


REGISTRY: dict[str, Function] = {}


def register(fn: Function) -> Function:
    REGISTRY[fn.name] = fn
    return fn


# ---- vector helpers (tuples; numpy is far slower for 3-vectors) -------------------------------
def v_norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def v_normalize(a):
    n = v_norm(a)
    if n == 0.0 or not math.isfinite(n):
        return (math.nan, math.nan, math.nan)
    return (a[0] / n, a[1] / n, a[2] / n)


def v_dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def v_cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def v_angle(a, b) -> float:
    """Angle between two vectors [rad]; NaN when either has zero length."""
    na, nb = v_norm(a), v_norm(b)
    if na == 0.0 or nb == 0.0:
        return math.nan
    c = v_dot(a, b) / (na * nb)
    return math.acos(max(-1.0, min(1.0, c)))


def orthonormal_basis(axis):
    """Two unit vectors orthogonal to the unit vector ``axis`` and to each other."""
    ax, ay, az = axis
    helper = (1.0, 0.0, 0.0) if abs(ax) < 0.9 else (0.0, 1.0, 0.0)
    u = v_normalize(v_cross(axis, helper))
    w = v_cross(axis, u)
    return u, w


def direction_in_band(draw, axis, min_angle: float, max_angle: float):
    """A direction uniform on the sphere band whose angle to ``axis`` is in [min, max] [rad]."""
    axis = v_normalize(axis)
    c_hi, c_lo = math.cos(min_angle), math.cos(max_angle)
    cos_t = c_lo + (c_hi - c_lo) * draw()
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    phi = TAU * draw()
    u, w = orthonormal_basis(axis)
    cp, sp = math.cos(phi) * sin_t, math.sin(phi) * sin_t
    return (axis[0] * cos_t + u[0] * cp + w[0] * sp,
            axis[1] * cos_t + u[1] * cp + w[1] * sp,
            axis[2] * cos_t + u[2] * cp + w[2] * sp)


# ---- distributions -----------------------------------------------------------------------------
def _uniform(draw, a, b):
    return a + (b - a) * draw()


def _check_finite_range(a, b):
    if not (math.isfinite(a) and math.isfinite(b)):
        return "the bounds must be finite"
    return _check_range(a, b)


def _check_range(a, b):
    if a > b:
        return f"empty range: lower bound {a:g} is above upper bound {b:g}"
    return None


def _loguniform(draw, a, b):
    return math.exp(math.log(a) + (math.log(b) - math.log(a)) * draw())


def _check_log(a, b):
    if a <= 0 or b <= 0:
        return "needs positive bounds"
    return _check_finite_range(a, b)


def _normal(draw, mu, sigma, lo=-math.inf, hi=math.inf):
    # Inverse-CDF sampling of the normal truncated to [lo, hi]: one draw, no rejection loop.
    if sigma <= 0:
        return min(max(mu, lo), hi)
    plo = _STD_NORMAL.cdf((lo - mu) / sigma) if lo > -math.inf else 0.0
    phi = _STD_NORMAL.cdf((hi - mu) / sigma) if hi < math.inf else 1.0
    p = plo + (phi - plo) * draw()
    p = min(max(p, 1e-15), 1.0 - 1e-15)
    return min(max(mu + sigma * _STD_NORMAL.inv_cdf(p), lo), hi)


def _randint(draw, a, b):
    lo, hi = int(math.ceil(a)), int(math.floor(b))
    return float(min(hi, lo + int(draw() * (hi - lo + 1))))


def _choice(draw, *xs):
    return xs[min(len(xs) - 1, int(draw() * len(xs)))]


def _isotropic(draw, x):
    return (x, x, x)


def _cone(draw, axis, angle):
    return direction_in_band(draw, axis, 0.0, angle)


def _ring(draw, axis, a0, a1):
    return direction_in_band(draw, axis, a0, a1)


def _bicone(draw, axis, angle):
    d = direction_in_band(draw, axis, 0.0, angle)
    return d if draw() < 0.5 else (-d[0], -d[1], -d[2])


def _sphere(draw):
    return direction_in_band(draw, (0.0, 1.0, 0.0), 0.0, math.pi)


def _check_angle(*args):
    for a in args:
        if isinstance(a, float) and not 0.0 <= a <= math.pi + 1e-12:
            return f"angle {math.degrees(a):g} deg is outside [0, 180] deg"
    return None


def _check_axis(axis, *rest):
    if isinstance(axis, tuple) and v_norm(axis) == 0.0:
        return "the axis of a direction distribution must not be the zero vector"
    if isinstance(axis, tuple) and not math.isfinite(v_norm(axis)):
        return "the axis of a direction distribution must have a finite length"
    return _check_angle(*rest)


def _check_ring(axis, a0, a1):
    msg = _check_axis(axis, a0, a1)
    if msg is None and isinstance(a0, float) and isinstance(a1, float) and a0 > a1:
        return "the smaller angle comes first"
    return msg


register(Function(name="uniform", params=("real", "real"), result="real", random=True, impl=_uniform,
                  support=lambda a, b: R.interval(R.lo(a), R.hi(b)), check=_check_finite_range,
                  doc="uniform(a, b): uniform on [a, b]"))
register(Function(name="loguniform", params=("real", "real"), result="real", random=True, impl=_loguniform,
                  support=lambda a, b: R.interval(R.lo(a), R.hi(b)), check=_check_log,
                  doc="loguniform(a, b): log-uniform on [a, b], a > 0"))
register(Function(name="normal", params=("real", "real", "real*"), result="real", random=True, impl=_normal,
                  support=lambda mu, s, lo=None, hi=None: R.interval(R.lo(lo) if lo is not None else -math.inf,
                                                                     R.hi(hi) if hi is not None else math.inf),
                  check=lambda mu, s, *b: ("needs a positive standard deviation" if s <= 0 else
                                           (_check_range(*b) if len(b) == 2 else None)),
                  arities=(2, 4), doc="normal(mu, sigma[, lo, hi]): normal, truncated to [lo, hi] when given"))
register(Function(name="randint", params=("real", "real"), result="real", random=True, impl=_randint,
                  support=lambda a, b: R.interval(R.lo(a), R.hi(b)), check=_check_finite_range,
                  doc="randint(a, b): a whole number uniform in {a, ..., b}"))
register(Function(name="choice", params=("any*",), result="same", random=True, impl=_choice,
                  support=lambda *xs: R.union(xs), doc="choice(x1, x2, ...): one of the values, uniformly"))
register(Function(name="isotropic", params=("real",), result="vec3", random=False, impl=lambda x: (x, x, x),
                  support=lambda x: R.box((x, x, x)), doc="isotropic(x): the vector [x, x, x]"))
register(Function(name="cone", params=("vec3", "real"), result="vec3", random=True, impl=_cone,
                  support=lambda ax, a: R.directions(ax, 0.0, R.hi(a)), check=_check_axis,
                  doc="cone(axis, angle): a unit direction within `angle` of `axis`"))
register(Function(name="ring", params=("vec3", "real", "real"), result="vec3", random=True, impl=_ring,
                  support=lambda ax, a0, a1: R.directions(ax, R.lo(a0), R.hi(a1)), check=_check_ring,
                  doc="ring(axis, a0, a1): a unit direction whose angle to `axis` is in [a0, a1]"))
register(Function(name="bicone", params=("vec3", "real"), result="vec3", random=True, impl=_bicone,
                  support=lambda ax, a: R.directions(ax, 0.0, R.hi(a), double=True), check=_check_axis,
                  doc="bicone(axis, angle): a unit direction within `angle` of `axis` or of `-axis`"))
register(Function(name="sphere", params=(), result="vec3", random=True, impl=_sphere,
                  support=lambda: R.directions(None, 0.0, math.pi), doc="sphere(): a uniform unit direction"))


# ---- pure functions ----------------------------------------------------------------------------
def _pure(name, params, result, impl, doc):
    register(Function(name=name, params=params, result=result, random=False, impl=impl, doc=doc))


_pure("norm", ("vec3",), "real", v_norm, "norm(v): Euclidean length")
_pure("normalize", ("vec3",), "vec3", v_normalize, "normalize(v): v / |v|")
_pure("dot", ("vec3", "vec3"), "real", v_dot, "dot(a, b)")
_pure("cross", ("vec3", "vec3"), "vec3", v_cross, "cross(a, b)")
_pure("maxc", ("vec3",), "real", max, "maxc(v): largest component")
_pure("minc", ("vec3",), "real", min, "minc(v): smallest component")
_pure("max", ("real", "real*"), "real", max, "max(a, b, ...)")
_pure("min", ("real", "real*"), "real", min, "min(a, b, ...)")
_pure("abs", ("real",), "real", abs, "abs(x)")
_pure("absv", ("vec3",), "vec3", lambda v: (abs(v[0]), abs(v[1]), abs(v[2])), "absv(v): componentwise |v|")
_pure("sqrt", ("real",), "real", lambda x: math.sqrt(x) if x >= 0 else math.nan, "sqrt(x)")
_pure("sin", ("real",), "real", math.sin, "sin(x), x in rad")
_pure("cos", ("real",), "real", math.cos, "cos(x), x in rad")
_pure("vec", ("real", "real", "real"), "vec3", lambda x, y, z: (x, y, z), "vec(x, y, z)")
_pure("with_x", ("vec3", "real"), "vec3", lambda v, x: (x, v[1], v[2]), "with_x(v, x): v with x replaced")
_pure("with_y", ("vec3", "real"), "vec3", lambda v, y: (v[0], y, v[2]), "with_y(v, y): v with y replaced")
_pure("with_z", ("vec3", "real"), "vec3", lambda v, z: (v[0], v[1], z), "with_z(v, z): v with z replaced")

# Names usable as constants anywhere.
BUILTIN_CONSTANTS = {"inf": math.inf, "pi": math.pi}
