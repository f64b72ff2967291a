"""The constraint kinds (paper, appendix "Constraints") as a registry.

A constraint has operands ``o_0 .. o_N``; some are *criteria* (written ``fixed``): they stay as
they are, and the others are resampled until the relation holds. Order kinds compare scalars, or
vectors componentwise; direction kinds compare angles between vectors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from .functions import v_angle

EQ_TOL = 1e-9
ANGLE_TOL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstraintKind:
    name: str
    family: str  # "order" | "dir"
    params: tuple[str, ...] = ()  # required keyword parameters
    fixed: str = "any"  # "any": any number of criteria; "one": exactly one; "some": at least one
    relation: Callable | None = None  # order kinds: rel(a, b) -> bool for neighbouring scalars
    doc: str = ""


KINDS: dict[str, ConstraintKind] = {}


def _register(k: ConstraintKind):
    KINDS[k.name] = k


def _close(a, b):
    return abs(a - b) <= EQ_TOL * max(1.0, abs(a), abs(b))


_register(ConstraintKind(name="less_eq", family="order", relation=lambda a, b: a <= b or _close(a, b),
                         doc="less_eq(o0, o1, ...): o0 <= o1 <= ..."))
_register(ConstraintKind(name="less", family="order", relation=lambda a, b: a < b,
                         doc="less(o0, o1, ...): o0 < o1 < ..."))
_register(ConstraintKind(name="larger_eq", family="order", relation=lambda a, b: a >= b or _close(a, b),
                         doc="larger_eq(o0, o1, ...): o0 >= o1 >= ..."))
_register(ConstraintKind(name="larger", family="order", relation=lambda a, b: a > b,
                         doc="larger(o0, o1, ...): o0 > o1 > ..."))
_register(ConstraintKind(name="eq", family="order", relation=_close, doc="eq(o0, o1, ...): o0 = o1 = ..."))
_register(ConstraintKind(name="same_dir", family="dir", fixed="one",
                         doc="same_dir(fixed d, v, ...): every v points along d"))
_register(ConstraintKind(name="oppo_dir", family="dir", fixed="one",
                         doc="oppo_dir(fixed d, v, ...): every v points against d"))
_register(ConstraintKind(name="similar_dir", family="dir", fixed="some", params=("angle",),
                         doc="similar_dir(fixed d, v, ..., angle = θ): every operand within θ of every criterion"))


def holds(kind: str, values: list, fixed: list[bool], params: dict) -> bool:
    """Whether the relation holds for these operand values."""
    k = KINDS[kind]
    if k.family == "order":
        rel = k.relation
        for a, b in zip(values, values[1:]):
            if isinstance(a, tuple):
                if not all(rel(x, y) for x, y in zip(a, b)):
                    return False
            elif not rel(a, b):
                return False
        return True
    crit = [v for v, f in zip(values, fixed) if f]
    if kind == "same_dir":
        target = 0.0
        return all(_angle_ok(v_angle(v, crit[0]), target) for v, f in zip(values, fixed) if not f)
    if kind == "oppo_dir":
        return all(_angle_ok(v_angle(v, crit[0]), math.pi) for v, f in zip(values, fixed) if not f)
    theta = params["angle"]
    for v in values:
        for c in crit:
            a = v_angle(v, c)
            if not (a <= theta + ANGLE_TOL):  # NaN (a zero vector) fails too
                return False
    return True


def _angle_ok(a, target):
    return abs(a - target) <= ANGLE_TOL
