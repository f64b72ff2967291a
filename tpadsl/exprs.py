"""Expressions: AST -> typed IR (compile time); IR -> closures and regions at sample time is
:mod:`tpadsl.closures`, queries on the IR :mod:`tpadsl.exprir`.

Expression IR is JSON data, one dict per node with a kind ``k`` and a type ``t``
(``real`` | ``vec3`` | ``str``)::

    {"k": "num", "v": 1.5 | [0, 1, 0]}        constant
    {"k": "str", "v": "cube"}
    {"k": "vec", "items": [e, e, e]}          vector of expressions
    {"k": "feat", "f": "Shape.size"}          a feature of the node being sampled
    {"k": "ref", "role": "sub", "f": "Motion.initial_position"}   a feature of a role's object
    {"k": "let", "name": "p_gt"}
    {"k": "op", "op": "+|-|*|/|+-", "a": e, "b": e}
    {"k": "neg", "a": e}     {"k": "comp", "a": e, "i": 0}
    {"k": "call", "f": "uniform", "args": [e, ...]}
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from . import ast
from .errors import ErrorSink, TpaNameError, TpaTypeError, did_you_mean
from .closures import build
from .functions import BUILTIN_CONSTANTS, REGISTRY

COMPONENTS = {"x": 0, "y": 1, "z": 2}


@dataclass(slots=True, kw_only=True)
class Scope:
    """What names mean where an expression is written."""

    consts: dict  # name -> IR constant node
    features: Callable | None = None  # features(parts) -> (key, type, nparts) | None, for the node itself
    feature_names: Callable | None = None  # () -> names for "did you mean"
    roles: dict = field(default_factory=dict)  # role -> resolver(parts, span) -> (key, type, nparts)
    lets: dict = field(default_factory=dict)  # let name -> type
    allow_random: bool = True
    where: str = "expression"


class _Fail(Exception):
    pass


def resolve(node: ast.Node, scope: Scope, sink: ErrorSink) -> dict | None:
    """Resolve and type one expression; errors go to ``sink``; None if it failed."""
    try:
        return _res(node, scope, sink)
    except _Fail:
        return None


def _fail(sink, err):
    sink.add(err)
    raise _Fail


def _chain(node):
    """``a.b.c`` as (["a", "b", "c"], span of a) when it is a pure name chain."""
    parts = []
    while isinstance(node, ast.Attr):
        parts.append(node.name)
        node = node.obj
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return parts[::-1]
    return None


def _components(e, rest, span, sink):
    for name in rest:
        if name not in COMPONENTS:
            _fail(sink, TpaNameError(f"unknown component '{name}'", span, hint="use .x, .y or .z"))
        if e["t"] != "vec3":
            _fail(sink, TpaTypeError(f"'.{name}' needs a vector, got {e['t']}", span))
        e = _fold({"k": "comp", "a": e, "i": COMPONENTS[name], "t": "real"})
    return e


def _res(node, scope: Scope, sink: ErrorSink) -> dict:
    e = _res_node(node, scope, sink)
    if e["k"] == "num" and _has_nan(e["v"]):
        # Folding gave NaN (0 / 0, inf - inf, sqrt(-1), ...): no value can satisfy or stand for it.
        _fail(sink, TpaTypeError("this expression is not a number (NaN) when evaluated", node.span))
    return e


def _has_nan(v) -> bool:
    if isinstance(v, (list, tuple)):
        return any(_has_nan(x) for x in v)
    return isinstance(v, float) and math.isnan(v)


def _res_node(node, scope: Scope, sink: ErrorSink) -> dict:
    if isinstance(node, ast.Num):
        return {"k": "num", "v": node.value, "t": "real"}
    if isinstance(node, ast.Str):
        return {"k": "str", "v": node.value, "t": "str"}
    if isinstance(node, ast.Vec):
        items = [_res(x, scope, sink) for x in node.items]
        if len(items) != 3:
            _fail(sink, TpaTypeError(f"a vector has 3 components, this one has {len(items)}", node.span))
        for x, it in zip(node.items, items):
            if it["t"] != "real":
                _fail(sink, TpaTypeError(f"a vector component must be a number, got {it['t']}", x.span))
        return _fold({"k": "vec", "items": items, "t": "vec3"})
    if isinstance(node, (ast.Name, ast.Attr)):
        parts = _chain(node)
        if parts is None:  # (expr).x
            base = _res(node.obj, scope, sink)
            return _components(base, [node.name], node.span, sink)
        return _name_chain(parts, node, scope, sink)
    if isinstance(node, ast.Index):
        base = _res(node.obj, scope, sink)
        idx = _res(node.index, scope, sink)
        if idx["k"] != "num" or idx["t"] != "real" or idx["v"] not in (0.0, 1.0, 2.0):
            _fail(sink, TpaTypeError("an index must be the constant 0, 1 or 2", node.index.span))
        if base["t"] != "vec3":
            _fail(sink, TpaTypeError(f"indexing needs a vector, got {base['t']}", node.span))
        return _fold({"k": "comp", "a": base, "i": int(idx["v"]), "t": "real"})
    if isinstance(node, ast.Neg):
        a = _res(node.operand, scope, sink)
        if a["t"] == "str":
            _fail(sink, TpaTypeError("cannot negate a string", node.span))
        return _fold({"k": "neg", "a": a, "t": a["t"]})
    if isinstance(node, ast.BinOp):
        a, b = _res(node.left, scope, sink), _res(node.right, scope, sink)
        return _binop(node, a, b, scope, sink)
    if isinstance(node, ast.Call):
        return _call(node, scope, sink)
    _fail(sink, TpaTypeError("not an expression", node.span))


def _binop(node, a, b, scope, sink):
    op = node.op
    if "str" in (a["t"], b["t"]):
        _fail(sink, TpaTypeError(f"'{op}' does not apply to strings", node.span))
    if op in ("+", "-", "+-", "*"):  # a number broadcasts over a vector
        t = "vec3" if "vec3" in (a["t"], b["t"]) else "real"
        t = "vec3" if "vec3" in (a["t"], b["t"]) else "real"
    else:  # "/"
        if b["t"] == "vec3" and a["t"] == "real":
            _fail(sink, TpaTypeError("cannot divide a number by a vector", node.span))
        t = a["t"]
    if op == "+-" and not scope.allow_random:
        _fail(sink, TpaTypeError(f"'±' draws a random sign, which a {scope.where} cannot do", node.span))
    return _fold({"k": "op", "op": op, "a": a, "b": b, "t": t})


def _name_chain(parts, node, scope: Scope, sink):
    head, span = parts[0], node.span
    if head in scope.lets:
        return _components({"k": "let", "name": head, "t": scope.lets[head]}, parts[1:], span, sink)
    if head in scope.roles:
        if len(parts) == 1:
            _fail(sink, TpaTypeError(f"'{head}' is an object, not a value", span,
                                     hint=f"use a feature of it, e.g. {head}.position"))
        key, t, used = scope.roles[head](parts[1:], span, sink)
        e = {"k": "ref", "role": head, "f": key, "t": t}
        return _components(e, parts[1 + used:], span, sink)
    local = scope.features(parts) if scope.features else None
    if head in scope.consts:
        if local is not None:
            _fail(sink, TpaNameError(f"'{head}' is both a constant and a feature of this node", span))
        return _components(dict(scope.consts[head]), parts[1:], span, sink)
    if head in BUILTIN_CONSTANTS:
        return _components({"k": "num", "v": BUILTIN_CONSTANTS[head], "t": "real"}, parts[1:], span, sink)
    if local is not None:
        key, t, used = local
        return _components({"k": "feat", "f": key, "t": t}, parts[used:], span, sink)
    names = list(scope.consts) + list(scope.lets) + list(scope.roles) + list(BUILTIN_CONSTANTS)
    if scope.feature_names:
        names += scope.feature_names()
    _fail(sink, TpaNameError(f"unknown name '{'.'.join(parts) if len(parts) <= 2 else head}'", span,
                             hint=did_you_mean(head, names)))


def _call(node: ast.Call, scope: Scope, sink):
    fn = REGISTRY.get(node.func)
    if fn is None:
        _fail(sink, TpaNameError(f"unknown function '{node.func}'", node.func_span,
                                 hint=did_you_mean(node.func, REGISTRY)))
    if fn.random and not scope.allow_random:
        _fail(sink, TpaTypeError(f"'{fn.name}' draws random numbers, which a {scope.where} cannot do",
                                 node.func_span))
    if not fn.arity_ok(len(node.args)):
        _fail(sink, TpaTypeError(f"'{fn.name}' takes {_arity(fn)} argument(s), got {len(node.args)}",
                                 node.span, hint=fn.doc))
    args = [_res(a, scope, sink) for a in node.args]
    for i, (a, x) in enumerate(zip(args, node.args)):
        want = fn.param_type(i)
        if want != "any" and a["t"] != want:
            _fail(sink, TpaTypeError(f"argument {i + 1} of '{fn.name}' must be {want}, got {a['t']}", x.span,
                                     hint=fn.doc))
    t = fn.result
    if t == "same":
        ts = {a["t"] for a in args}
        if len(ts) != 1:
            _fail(sink, TpaTypeError(f"the arguments of '{fn.name}' must share one type, got {sorted(ts)}",
                                     node.span))
        t = ts.pop()
    if fn.check and all(a["k"] in ("num", "str") for a in args):
        msg = fn.check(*[_val(a) for a in args])
        if msg:
            from .errors import TpaUnsatisfiableError
            _fail(sink, TpaUnsatisfiableError(f"{fn.name}: {msg}", node.span))
    return _fold({"k": "call", "f": fn.name, "args": args, "t": t})


def _arity(fn):
    if fn.arities:
        return " or ".join(str(n) for n in fn.arities)
    if fn.params and fn.params[-1].endswith("*"):
        return f"at least {len(fn.params)}"
    return str(len(fn.params))


def _val(e):
    v = e["v"]
    return tuple(v) if isinstance(v, list) else v


def is_const(e) -> bool:
    return e["k"] in ("num", "str")


def _fold(e: dict) -> dict:
    """Constant folding: a deterministic node with constant children becomes a constant."""
    k = e["k"]
    if k == "vec" and all(x["k"] == "num" for x in e["items"]):
        return {"k": "num", "v": [x["v"] for x in e["items"]], "t": "vec3"}
    kids = {"op": ("a", "b"), "neg": ("a",), "comp": ("a",)}.get(k)
    if kids and all(e[c]["k"] == "num" for c in kids) and not (k == "op" and e["op"] == "+-"):
        return _const(evaluate(e), e["t"])
    if k == "call" and not REGISTRY[e["f"]].random and all(is_const(a) for a in e["args"]):
        return _const(evaluate(e), e["t"])
    return e


def _const(v, t):
    if t == "str":
        return {"k": "str", "v": v, "t": t}
    return {"k": "num", "v": list(v) if isinstance(v, tuple) else v, "t": t}


def evaluate(e: dict):
    """Evaluate a deterministic expression with no references (used for constants)."""
    f = build(e)
    return f(_ConstCtx())


class _ConstCtx:
    memo = None
    feats: dict = {}
    roles: dict = {}
    lets: dict = {}

    @staticmethod
    def draw():  # pragma: no cover - only deterministic expressions are folded
        raise RuntimeError("random draw in a constant expression")


def to_text(e: dict) -> str:
    """A compact source-like rendering of an expression (for scene files and messages)."""
    k = e["k"]
    if k == "num":
        v = e["v"]
        return "[" + ", ".join(f"{x:g}" for x in v) + "]" if isinstance(v, list) else f"{v:g}"
    if k == "str":
        return f'"{e["v"]}"'
    if k == "vec":
        return "[" + ", ".join(to_text(x) for x in e["items"]) + "]"
    if k == "feat":
        return e["f"]
    if k == "ref":
        return f"{e['role']}.{e['f']}"
    if k == "let":
        return e["name"]
    if k == "op":
        op = "±" if e["op"] == "+-" else e["op"]
        return f"({to_text(e['a'])} {op} {to_text(e['b'])})"
    if k == "neg":
        return f"-{to_text(e['a'])}"
    if k == "comp":
        return f"{to_text(e['a'])}.{'xyz'[e['i']]}"
    return f"{e['f']}(" + ", ".join(to_text(a) for a in e["args"]) + ")"
