"""Pass 4, dynamic models: roles, lets, constraints, variants, relations, conditions.

A dynamic model is a tree of blocks. The model's own block holds its roles, lets and basic
constraints; ``variant`` blocks are alternatives drawn by weight (one per group of siblings);
``relation`` blocks (at the top) are the "from" / "to" / ... relations, one drawn among those whose
roles the scene can fill, ``none`` (implicit, weight 1) included; ``when`` blocks apply when their
conditions on the drawn relation and variants hold. Later ``let`` bindings shadow earlier ones.
"""

from __future__ import annotations

import math

from .. import ast
from .. import regions as R
from ..constraints import KINDS, holds
from ..errors import (TpaCycleError, TpaNameError, TpaTypeError, TpaUnsatisfiableError, did_you_mean)
from ..exprs import Scope, _Fail, build_region, evaluate, is_const, is_random, resolve, to_text, walk
from ..loader import lookup
from ..span import Span
from .context import Ambiguous


def compile_dynamics(comp, pools) -> dict:
    out = {}
    for key, df in comp.d.dynamics.items():
        dm = _DynamicCompiler(comp, pools, key, df)
        out[key] = dm.run()
    if not out:
        comp.sink.add(TpaUnsatisfiableError("the grammar defines no dynamic model",
                                            _first_span(comp)))
    return out


def _first_span(comp):
    for df in list(comp.d.productions.values()) + list(comp.d.nodes.values()):
        return df.node.span
    if comp.d.start is not None:
        return comp.d.start[0].span
    top = comp.d.files[0] if comp.d.files else "<string>"
    return Span(file=top, line=1, col=1, end_line=1, end_col=1)


class _DynamicCompiler:
    def __init__(self, comp, pools, key, df):
        self.c, self.pools, self.key, self.df = comp, pools, key, df
        self.sink = comp.sink
        # let name -> {name it reads: span of the (first) let definition that reads it}
        self.let_edges: dict[str, dict] = {}
        self.relation_roles: dict[str, dict] = {}

    def run(self) -> dict:
        decl: ast.Dynamic = self.df.node
        items = list(decl.items)
        for ext, _prefix in self.df.extends:
            items += list(ext.items)
        # Relation roles are visible in `when relation == R` blocks anywhere in the model.
        for it in items:
            if isinstance(it, ast.Block) and it.kind == "relation":
                self.relation_roles[it.name] = {r.name: r for r in it.items if isinstance(r, ast.Role)}
        self.variant_names = set()
        stack = list(items)
        while stack:
            it = stack.pop()
            if isinstance(it, ast.Block):
                if it.kind == "variant":
                    self.variant_names.add(it.name)
                stack += list(it.items)
        block = self._block(None, items, roles={}, lets={}, top=True, in_relation=None)
        relations = block.pop("relations")
        self._let_cycles()
        self._feasible(block["roles"], decl.name.span, f"dynamic model {self.key}")
        for rel in relations:
            self._feasible(block["roles"] + rel["roles"], rel["_span"], f"relation '{rel['name']}' of {self.key}")
            del rel["_span"]
        return {"name": self.key, "span": str(decl.span), "block": block, "relations": relations,
                "min_objects": len(block["roles"])}

    # ---- blocks --------------------------------------------------------------------------------
    def _block(self, blk, items, *, roles, lets, top, in_relation):
        roles = dict(roles)
        lets = dict(lets)
        out = {"name": blk.name if blk else None, "kind": blk.kind if blk else "model",
               "weight": (blk.weight if blk and blk.weight is not None else 1.0),
               "conds": [], "roles": [], "lets": [], "constraints": [], "variants": [], "whens": []}
        if top:
            out["relations"] = []
        if blk is not None:
            out["span"] = str(blk.span)
            if blk.weight is not None and (not math.isfinite(blk.weight) or blk.weight < 0):
                self.sink.add(TpaTypeError("a weight must be a finite, non-negative number", blk.span))
            for cond in blk.conds:
                out["conds"].append({"key": cond.key, "negate": cond.negate, "value": cond.value})
                known = set(self.relation_roles) | {"none"} if cond.key == "relation" else self.variant_names
                if cond.value not in known:
                    self.sink.add(TpaNameError(f"dynamic model {self.key} has no {cond.key} '{cond.value}'",
                                               cond.span, hint=did_you_mean(cond.value, known)))
                if cond.key == "relation" and not cond.negate:
                    for rname, r in self.relation_roles.get(cond.value, {}).items():
                        roles.setdefault(rname, self._role_resolver(r))
        for it in items:
            if isinstance(it, ast.Role):
                if it.name in roles:
                    self.sink.add(TpaNameError(f"role '{it.name}' is already defined", it.span))
                    continue
                pool = self._pool(it)
                roles[it.name] = self._role_resolver(it)
                out["roles"].append({"name": it.name, "pool": pool, "span": str(it.span)})
        scope_lets = dict(lets)
        for it in items:
            if isinstance(it, ast.Let):
                if any(l["name"] == it.name for l in out["lets"]):
                    self.sink.add(TpaNameError(f"let '{it.name}' is defined twice in one block", it.span))
                    continue
                if it.name in roles:
                    self.sink.add(TpaNameError(f"let '{it.name}' has the name of a role", it.span,
                                               hint="rename the let"))
                    continue
                inner = {k: v for k, v in scope_lets.items() if k != it.name}
                if it.name not in self.c.const_scope(self.df.prefix) and _mentions(it.expr, it.name):
                    # Lets are looked up by name when sampled, so this one would call itself.
                    self.sink.add(TpaCycleError(f"let '{it.name}' is defined in terms of itself", it.span,
                                                hint="a let cannot refer to the let it shadows: rename one"
                                                if it.name in lets else None))
                    scope_lets[it.name] = lets.get(it.name, "real")
                    continue
                e = resolve(it.expr, self._scope(roles, inner), self.sink)
                if e is None:
                    scope_lets[it.name] = lets.get(it.name, "real")
                    continue
                if it.name in lets and lets[it.name] != e["t"]:
                    self.sink.add(TpaTypeError(f"let '{it.name}' shadows a {lets[it.name]} with a {e['t']}", it.span))
                scope_lets[it.name] = e["t"]
                edges = self.let_edges.setdefault(it.name, {})
                for n in walk(e):
                    if n["k"] == "let":
                        edges.setdefault(n["name"], it.span)
                out["lets"].append({"name": it.name, "expr": e, "span": str(it.span)})
        for it in items:
            if isinstance(it, ast.Constraint):
                c = self._constraint(it, self._scope(roles, scope_lets))
                if c is not None:
                    out["constraints"].append(c)
            elif isinstance(it, ast.Block):
                if it.kind == "relation":
                    if not top:
                        self.sink.add(TpaTypeError("relations are declared at the top of a dynamic model", it.span))
                        continue
                    if any(r["name"] == it.name for r in out["relations"]):
                        self.sink.add(TpaNameError(f"relation '{it.name}' is defined twice", it.span))
                        continue
                    b = self._block(it, it.items, roles=roles, lets=scope_lets, top=False, in_relation=it.name)
                    b["_span"] = it.span
                    out["relations"].append(b)
                elif it.kind == "variant":
                    if any(v["name"] == it.name for v in out["variants"]):
                        self.sink.add(TpaNameError(f"variant '{it.name}' is defined twice", it.span))
                        continue
                    out["variants"].append(self._block(it, it.items, roles=roles, lets=scope_lets, top=False,
                                                       in_relation=in_relation))
                else:
                    w = self._block(it, it.items, roles=roles, lets=scope_lets, top=False, in_relation=in_relation)
                    for r in w["roles"]:
                        self.sink.add(TpaTypeError("declare roles in the model, a variant or a relation, "
                                                   "not in a 'when' block", it.span))
                    out["whens"].append(w)
        if out["variants"] and sum(v["weight"] for v in out["variants"]) <= 0:
            self.sink.add(TpaUnsatisfiableError("the variant weights sum to zero", blk.span if blk else self.df.node.span))
        return out

    def _scope(self, roles, lets):
        return Scope(consts=self.c.const_scope(self.df.prefix), roles=roles, lets=lets, where="dynamic model")

    # ---- roles ---------------------------------------------------------------------------------
    def _pool(self, role: ast.Role) -> str:
        p = role.pool
        if p in self.pools:
            return p
        key = lookup(self.c.nodes, p, self.df.prefix)
        if key is not None and key in self.pools:
            return key
        self.sink.add(TpaNameError(f"unknown object pool '{p}' for role '{role.name}'", role.pool_span,
                                   hint=did_you_mean(p, self.pools) or "pools: target, collision, any or a node name"))
        return p

    def _role_resolver(self, role: ast.Role):
        pool = role.pool if role.pool in self.pools else lookup(self.c.nodes, role.pool, self.df.prefix)
        known = pool is not None and pool in self.pools
        nodes = self.pools[pool]["nodes"] if known else []

        def resolver(parts, span, sink):
            if not known:  # the unknown pool is reported once, at the role
                raise _Fail
            hits = {}
            for n in nodes:
                info = self.c.nodes[n]
                try:
                    h = info.find(list(parts))
                except Ambiguous:
                    h = None
                hits[n] = h
            found = {n: h for n, h in hits.items() if h is not None}
            if not nodes:
                from ..exprs import _fail
                _fail(sink, TpaNameError(f"role '{role.name}' has no objects to draw from", span))
            if len(found) != len(nodes):
                from ..exprs import _fail
                missing = [n for n in nodes if n not in found]
                names = []
                for n in nodes:
                    names += self.c.nodes[n].names()
                if not found:
                    _fail(sink, TpaNameError(f"objects of role '{role.name}' have no feature '{'.'.join(parts[:2])}'",
                                             span, hint=did_you_mean(parts[0], names)))
                _fail(sink, TpaTypeError(f"feature '{'.'.join(parts[:2])}' is not defined for every object of role "
                                         f"'{role.name}' ({', '.join(missing)} lack it)", span,
                                         hint=f"narrow the role's pool, e.g. 'role {role.name}: target'"))
            keys = {(h[0], h[1], h[2]) for h in found.values()}
            if len(keys) != 1:
                from ..exprs import _fail
                _fail(sink, TpaTypeError(f"'{'.'.join(parts[:2])}' means different features for different objects "
                                         f"of role '{role.name}'", span))
            return keys.pop()
        return resolver

    def _feasible(self, roles, span, what):
        if not self.c.symbols_complete:  # object counts are unknown while a production has errors
            return
        if any(r["pool"] not in self.pools for r in roles):  # reported at the role
            return
        need: dict[str, int] = {}
        for r in roles:
            need[r["pool"]] = need.get(r["pool"], 0) + 1
        total = len(roles)
        for pool, n in need.items():
            mx = self.pools.get(pool, {}).get("max", 0)
            if mx is not None and n > mx:
                self.sink.add(TpaUnsatisfiableError(
                    f"{what} needs {n} object(s) from pool '{pool}', but the grammar produces at most {mx}", span))
                return
        mx_any = self.pools.get("any", {}).get("max", 0)
        if mx_any is not None and total > mx_any:
            self.sink.add(TpaUnsatisfiableError(
                f"{what} needs {total} distinct objects, but the grammar produces at most {mx_any}", span))

    def _let_cycles(self):
        state = {}

        def visit(n, path):
            if state.get(n) == 2:
                return
            if state.get(n) == 1:
                cyc = path[path.index(n):] + [n]
                self.sink.add(TpaCycleError(f"lets of {self.key} depend on each other in a cycle: "
                                            + " -> ".join(cyc), self.let_edges[cyc[0]][cyc[1]]))
                return
            state[n] = 1
            for m in sorted(self.let_edges.get(n, ())):
                if m in self.let_edges:
                    visit(m, path + [n])
            state[n] = 2

        for n in list(self.let_edges):
            visit(n, [])

    # ---- constraints ---------------------------------------------------------------------------
    def _constraint(self, it: ast.Constraint, scope: Scope):
        kind = KINDS.get(it.kind)
        if kind is None:
            self.sink.add(TpaNameError(f"unknown constraint kind '{it.kind}'", it.kind_span,
                                       hint=did_you_mean(it.kind, KINDS) or "kinds: " + ", ".join(KINDS)))
            return None
        ops = []
        ok = True
        for op in it.operands:
            e = resolve(op.expr, scope, self.sink)
            if e is None:
                ok = False
                continue
            ops.append({"fixed": op.fixed, "expr": e, "text": to_text(e), "span": str(op.span), "_ast": op})
        params = {}
        seen = set()
        for name, expr, span in it.kwargs:
            if name in seen:
                self.sink.add(TpaNameError(f"parameter '{name}' is given twice", span))
                continue
            seen.add(name)
            if name not in kind.params:
                self.sink.add(TpaNameError(f"{it.kind} has no parameter '{name}'", span,
                                           hint=did_you_mean(name, kind.params) or
                                           (f"parameters: {', '.join(kind.params)}" if kind.params else "it takes none")))
                continue
            e = resolve(expr, Scope(consts=self.c.const_scope(self.df.prefix), allow_random=False,
                                    where="constraint parameter"), self.sink)
            if e is not None:
                if e["k"] != "num" or e["t"] != "real":
                    self.sink.add(TpaTypeError(f"'{name}' must be a constant number", expr.span))
                elif name == "angle" and not 0.0 <= e["v"] <= math.pi:
                    self.sink.add(TpaUnsatisfiableError(f"angle {math.degrees(e['v']):g} deg is outside [0, 180] deg",
                                                        expr.span))
                else:
                    params[name] = e["v"]
        for p in kind.params:
            if p not in params and not any(n == p for n, _, _ in it.kwargs):
                self.sink.add(TpaTypeError(f"{it.kind} needs '{p} = ...'", it.span, hint=kind.doc))
                ok = False
        if not ok:
            return None
        if len(ops) < 2:
            self.sink.add(TpaTypeError(f"{it.kind} needs at least two operands", it.span, hint=kind.doc))
            return None
        if not self._check_types(it, kind, ops):
            return None
        self._check_feasible(it, kind, ops, params)
        for o in ops:
            del o["_ast"]
        return {"kind": it.kind, "span": str(it.span), "operands": ops, "params": params}

    def _check_types(self, it, kind, ops) -> bool:
        good = True
        types = {o["expr"]["t"] for o in ops}
        if "str" in types:
            self.sink.add(TpaTypeError(f"{it.kind} compares numbers or vectors, not strings", it.span))
            return False
        if kind.family == "dir":
            for o in ops:
                if o["expr"]["t"] != "vec3":
                    self.sink.add(TpaTypeError(f"{it.kind} needs vector operands; '{o['text']}' is a number",
                                               o["_ast"].span))
                    good = False
        elif len(types) > 1:
            self.sink.add(TpaTypeError(f"{it.kind} mixes numbers and vectors", it.span))
            good = False
        nfixed = sum(o["fixed"] for o in ops)
        if kind.fixed == "one" and nfixed != 1:
            self.sink.add(TpaTypeError(f"{it.kind} takes exactly one 'fixed' operand, got {nfixed}", it.span))
            good = False
        if kind.fixed == "some" and nfixed < 1:
            self.sink.add(TpaTypeError(f"{it.kind} needs at least one 'fixed' operand", it.span))
            good = False
        for o in ops:
            e = o["expr"]
            if o["fixed"] or is_const(e):
                continue
            target = e["a"] if e["k"] == "comp" else e
            if target["k"] != "ref":
                self.sink.add(TpaTypeError(f"operand '{o['text']}' can't be resampled: only a feature of an object "
                                           "(or one component of it) can", o["_ast"].span,
                                           hint="mark it 'fixed' if it should stay as it is"))
                good = False
            elif kind.family == "dir" and e["k"] == "comp":
                self.sink.add(TpaTypeError(f"{it.kind} resamples whole vectors, not '{o['text']}'", o["_ast"].span))
                good = False
        return good

    def _check_feasible(self, it, kind, ops, params):
        """Constraints false on constants alone, and bounds no label of a feature can meet."""
        if all(is_const(o["expr"]) for o in ops):
            vals = [_tup(evaluate(o["expr"])) for o in ops]
            if not holds(it.kind, vals, [o["fixed"] or True for o in ops], params):
                self.sink.add(TpaUnsatisfiableError(f"{it.kind}({', '.join(o['text'] for o in ops)}) is false: its "
                                                    "operands are all constants", it.span))
            return
        fixed_consts = [(i, _tup(evaluate(o["expr"]))) for i, o in enumerate(ops) if o["fixed"] and is_const(o["expr"])
                        and not is_random(o["expr"])]
        if kind.family == "dir":
            crit = [v for i, v in fixed_consts]
            for i, v in fixed_consts:
                if isinstance(v, tuple) and not any(v):
                    self.sink.add(TpaUnsatisfiableError(f"{it.kind} can never hold: the zero vector has no "
                                                        "direction", ops[i]["_ast"].span))
                    return
            for a in range(len(crit)):
                for b in range(a + 1, len(crit)):
                    if not holds(it.kind, [crit[a], crit[b]], [True, False], params):
                        self.sink.add(TpaUnsatisfiableError(f"the fixed operands of {it.kind} disagree", it.span))
            return
        if kind.name == "eq" or not fixed_consts:
            if kind.name == "eq" and len(fixed_consts) > 1 and not holds("eq", [v for _, v in fixed_consts],
                                                                          [True] * len(fixed_consts), {}):
                self.sink.add(TpaUnsatisfiableError("the fixed operands of eq are different constants", it.span))
            return
        ascending = kind.name in ("less", "less_eq")
        for i, o in enumerate(ops):
            if o["fixed"] or o["expr"]["k"] not in ("ref",) or o["expr"]["t"] != "real":
                continue
            lows = [v for j, v in fixed_consts if (j < i) == ascending]
            highs = [v for j, v in fixed_consts if (j > i) == ascending]
            lo = max(lows) if lows else -math.inf
            hi = min(highs) if highs else math.inf
            if lo > hi:
                self.sink.add(TpaUnsatisfiableError(f"no value of '{o['text']}' lies between {lo:g} and {hi:g}", it.span))
                continue
            hull = self._feature_hull(o["expr"])
            if hull is None:
                continue
            if hull.hi < lo or hull.lo > hi:
                self.sink.add(TpaUnsatisfiableError(
                    f"{it.kind} can never hold: every label of '{o['text']}' lies in [{hull.lo:g}, {hull.hi:g}], "
                    f"but it must be in [{lo:g}, {hi:g}]", it.span))

    def _feature_hull(self, ref):
        """The hull of a scalar feature's label supports across a role's nodes, when constant."""
        role = ref["role"]
        pool = None
        for r in self._all_roles():
            if r.name == role:
                pool = r.pool if r.pool in self.pools else lookup(self.c.nodes, r.pool, self.df.prefix)
        if pool is None:
            return None
        regs = []
        for n in self.pools.get(pool, {}).get("nodes", []):
            f = self.c.nodes[n].feature(ref["f"])
            if f is None:
                return None
            labels = list(f.labels) + [lab for cse in f.cases for lab in cse.labels]
            for lab in labels:
                e = resolve(lab.expr, Scope(consts=self.c.const_scope(f.prefix), features=lambda p: None),
                            _NullSink())
                if e is None or any(x["k"] in ("feat", "ref", "let") for x in walk(e)):
                    return None
                reg = build_region(e)(None)
                if not isinstance(reg, R.Interval):
                    return None
                regs.append(reg)
        return R.hull(regs) if regs else None

    def _all_roles(self):
        decl = self.df.node
        items = list(decl.items)
        for ext, _ in self.df.extends:
            items += list(ext.items)
        stack = items
        while stack:
            it = stack.pop()
            if isinstance(it, ast.Role):
                yield it
            elif isinstance(it, ast.Block):
                stack += list(it.items)


def _mentions(node, name: str) -> bool:
    """Whether an expression's AST reads ``name`` (as a plain name or the head of ``name.x``)."""
    if isinstance(node, ast.Name):
        return node.id == name
    if isinstance(node, ast.Attr):
        return _mentions(node.obj, name)
    if isinstance(node, ast.Index):
        return _mentions(node.obj, name) or _mentions(node.index, name)
    if isinstance(node, ast.Neg):
        return _mentions(node.operand, name)
    if isinstance(node, ast.BinOp):
        return _mentions(node.left, name) or _mentions(node.right, name)
    if isinstance(node, ast.Vec):
        return any(_mentions(x, name) for x in node.items)
    if isinstance(node, ast.Call):
        return any(_mentions(x, name) for x in node.args)
    return False


class _NullSink:
    def add(self, e):
        pass


def _tup(v):
    return tuple(v) if isinstance(v, list) else v
