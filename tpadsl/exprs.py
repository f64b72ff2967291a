"""Expressions: AST -> typed IR (compile time) and IR -> closures and regions (sample time).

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
    {"k": "lookup", "table": "shape_extents", "key": e, "entries": {"cube": [1, 1, 1], ...}}
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import Callable

from . import ast
from . import regions as R
from .errors import ErrorSink, TpaNameError, TpaTypeError, did_you_mean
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
    tables: dict = field(default_factory=dict)  # table name -> {"t": type, "entries": {key: value}}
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
    if isinstance(node, ast.Index) and isinstance(node.obj, ast.Name) and node.obj.id in scope.tables \
            and node.obj.id not in scope.lets and node.obj.id not in scope.roles:
        return _lookup(node, scope, sink)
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


def _lookup(node, scope: Scope, sink):
    """``T[key]``: a table entry chosen by a string (usually a symbol feature)."""
    name = node.obj.id
    table = scope.tables[name]
    key = _res(node.index, scope, sink)
    if key["t"] != "str":
        _fail(sink, TpaTypeError(f"table '{name}' is keyed by strings, got a {key['t']}", node.index.span))
    if key["k"] == "str" and key["v"] not in table["entries"]:
        _fail(sink, TpaNameError(f"table '{name}' has no entry \"{key['v']}\"", node.index.span,
                                 hint=did_you_mean(key["v"], table["entries"])))
    return _fold({"k": "lookup", "table": name, "key": key, "entries": table["entries"], "t": table["t"]})


def table_keys(e: dict):
    """Every (table name, key expression, entries) looked up in an expression."""
    for n in walk(e):
        if n["k"] == "lookup":
            yield n["table"], n["key"], n["entries"]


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
    if k == "lookup" and e["key"]["k"] == "str":
        return _const(_tup(e["entries"][e["key"]["v"]]), e["t"])
    kids = {"op": ("a", "b"), "neg": ("a",), "comp": ("a",)}.get(k)
    if kids and all(e[c]["k"] == "num" for c in kids) and not (k == "op" and e["op"] == "+-"):
        return _const(evaluate(e), e["t"])
    if k == "call" and not REGISTRY[e["f"]].random and all(is_const(a) for a in e["args"]):
        return _const(evaluate(e), e["t"])
    return e


def _tup(v):
    return tuple(v) if isinstance(v, list) else v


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


def walk(e: dict):
    """Every node of an expression tree, depth first."""
    yield e
    for c in ("a", "b", "key"):
        if c in e:
            yield from walk(e[c])
    for x in e.get("items", ()) or ():
        yield from walk(x)
    for x in e.get("args", ()) or ():
        yield from walk(x)


def is_random(e: dict) -> bool:
    return any((n["k"] == "call" and REGISTRY[n["f"]].random) or (n["k"] == "op" and n["op"] == "+-")
               for n in walk(e))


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
    if k == "lookup":
        return f"{e['table']}[{to_text(e['key'])}]"
    return f"{e['f']}(" + ", ".join(to_text(a) for a in e["args"]) + ")"


# ---- sample time: closures ---------------------------------------------------------------------
class _Ids:
    n = 0


def _vec_op(op):
    if op == "+":
        return lambda a, b: (a[0] + b[0], a[1] + b[1], a[2] + b[2])
    if op == "-":
        return lambda a, b: (a[0] - b[0], a[1] - b[1], a[2] - b[2])
    if op == "*":
        return lambda a, b: (a[0] * b[0], a[1] * b[1], a[2] * b[2])
    return lambda a, b: (a[0] / b[0] if b[0] else math.copysign(math.inf, a[0]) if a[0] else math.nan,
                         a[1] / b[1] if b[1] else math.copysign(math.inf, a[1]) if a[1] else math.nan,
                         a[2] / b[2] if b[2] else math.copysign(math.inf, a[2]) if a[2] else math.nan)


def _div(a, b):
    if b == 0.0:
        return math.copysign(math.inf, a) if a else math.nan
    return a / b


_SCALAR = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": _div}


def build(e: dict, memo: bool = True) -> Callable:
    """A closure ``f(ctx) -> value`` for an expression IR node.

    ``ctx`` provides ``draw()`` (a U[0,1) source), ``memo`` (a dict that makes random draws
    stick for one attempt, or None), ``feats`` (the values of the node being sampled),
    ``roles`` (role -> object) and ``lets`` (name -> closure). With ``memo=False`` random draws
    never stick (label values, drawn once each), which is faster.
    """
    k = e["k"]
    if k in ("num", "str"):
        v = e["v"]
        v = tuple(float(x) for x in v) if isinstance(v, list) else (float(v) if k == "num" else v)
        return lambda ctx: v
    if k == "vec":
        fx, fy, fz = (build(x, memo) for x in e["items"])
        return lambda ctx: (fx(ctx), fy(ctx), fz(ctx))
    if k == "feat":
        key = e["f"]
        return lambda ctx: ctx.feats[key]
    if k == "ref":
        role, key = e["role"], e["f"]
        return lambda ctx: ctx.roles[role].values[key]
    if k == "let":
        name = e["name"]
        return lambda ctx: ctx.lets[name](ctx)
    if k == "neg":
        fa = build(e["a"], memo)
        if e["t"] == "vec3":
            return lambda ctx: tuple(-x for x in fa(ctx))
        return lambda ctx: -fa(ctx)
    if k == "comp":
        fa, i = build(e["a"], memo), e["i"]
        return lambda ctx: fa(ctx)[i]
    if k == "op":
        return _build_op(e, memo)
    if k == "lookup":
        return _build_lookup(e, memo)
    return _build_call(e, memo)


def _build_lookup(e, memo):
    fk, name = build(e["key"], memo), e["table"]
    entries = {k: (tuple(float(x) for x in v) if isinstance(v, list) else v) for k, v in e["entries"].items()}

    def look(ctx):
        key = fk(ctx)
        try:
            return entries[key]
        except KeyError:
            from .errors import SampleError
            raise SampleError(f"table '{name}' has no entry \"{key}\" (add it, e.g. with `tpadsl assets extents`)")
    return look


def _memoised(f, memo=True):
    if not memo:
        return f
    _Ids.n += 1
    key = _Ids.n

    def g(ctx):
        memo = ctx.memo
        if memo is None:
            return f(ctx)
        if key in memo:
            return memo[key]
        v = memo[key] = f(ctx)
        return v
    return g


def _build_op(e, memo):
    fa, fb, op = build(e["a"], memo), build(e["b"], memo), e["op"]
    ta, tb = e["a"]["t"], e["b"]["t"]
    if op == "+-":
        if e["t"] == "vec3":
            signs = _memoised(lambda ctx: tuple(1.0 if ctx.draw() < 0.5 else -1.0 for _ in range(3)), memo)
            return lambda ctx: tuple(x + s * y for x, s, y in zip(fa(ctx), signs(ctx), fb(ctx)))
        sign = _memoised(lambda ctx: 1.0 if ctx.draw() < 0.5 else -1.0, memo)
        return lambda ctx: fa(ctx) + sign(ctx) * fb(ctx)
    if ta == "real" and tb == "real":
        g = _SCALAR[op]
        return lambda ctx: g(fa(ctx), fb(ctx))
    vop = _vec_op(op)
    if ta == "real":
        return lambda ctx: vop((fa(ctx),) * 3, fb(ctx))
    if tb == "real":
        return lambda ctx: vop(fa(ctx), (fb(ctx),) * 3)
    return lambda ctx: vop(fa(ctx), fb(ctx))


def _build_call(e, memo):
    fn = REGISTRY[e["f"]]
    fargs = [build(a, memo) for a in e["args"]]
    impl = fn.impl
    if not fn.random:
        if len(fargs) == 1:
            f0 = fargs[0]
            return lambda ctx: impl(f0(ctx))
        return lambda ctx: impl(*[f(ctx) for f in fargs])
    args = e["args"]
    if fn.name == "uniform" and all(a["k"] == "num" for a in args):
        lo, width = float(args[0]["v"]), float(args[1]["v"]) - float(args[0]["v"])  # the common case, inlined
        return _memoised(lambda ctx: lo + width * ctx.draw(), memo)
    if len(fargs) == 2:
        f0, f1 = fargs
        return _memoised(lambda ctx: impl(ctx.draw, f0(ctx), f1(ctx)), memo)
    return _memoised(lambda ctx: impl(ctx.draw, *[f(ctx) for f in fargs]), memo)


# ---- sample time: regions ----------------------------------------------------------------------
def build_region(e: dict) -> Callable:
    """A closure ``r(ctx) -> region`` bounding every value the expression can take."""
    k = e["k"]
    if k not in ("num", "str") and not is_random(e):
        f = build(e, memo=False)  # deterministic: evaluating it is exact and much faster
        return lambda ctx: R.point(f(ctx))
    if k in ("num", "str"):
        v = e["v"]
        reg = R.point(tuple(float(x) for x in v) if isinstance(v, list) else (float(v) if k == "num" else v))
        return lambda ctx: reg
    if k in ("feat", "ref", "let"):
        f = build(e)
        return lambda ctx: R.point(f(ctx))
    if k == "vec":
        fs = [build_region(x) for x in e["items"]]
        return lambda ctx: R.box([f(ctx) for f in fs])
    if k == "neg":
        fa = build_region(e["a"])
        return lambda ctx: R.neg(fa(ctx))
    if k == "comp":
        fa, i = build_region(e["a"]), e["i"]
        return lambda ctx: R.component(fa(ctx), i)
    if k == "op":
        fa, fb, op = build_region(e["a"]), build_region(e["b"]), e["op"]
        return lambda ctx: R.arith(op, fa(ctx), fb(ctx))
    fn = REGISTRY[e["f"]]
    fargs = [build_region(a) for a in e["args"]]
    if fn.support is not None:
        sup = fn.support
        return lambda ctx: sup(*[f(ctx) for f in fargs])
    if fn.name in ("with_x", "with_y", "with_z"):
        i = "xyz".index(fn.name[-1])

        def with_c(ctx):
            v, c = fargs[0](ctx), fargs[1](ctx)
            if not isinstance(v, R.Box):
                v = R.Box((R.EVERYTHING,) * 3)
            ivs = list(v.ivs)
            ivs[i] = c if isinstance(c, R.Interval) else R.EVERYTHING
            return R.Box(tuple(ivs))
        return with_c
    f = build(e)
    t = e["t"]

    def generic(ctx):
        regs = [g(ctx) for g in fargs]
        if all(R._point_value(r) is not None or isinstance(r, R.Values) and len(r.items) == 1 for r in regs):
            return R.point(f(ctx))
        return R.EVERYTHING if t == "real" else R.Box((R.EVERYTHING,) * 3)
    return generic
