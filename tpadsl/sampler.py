"""The scene sampler (paper, "Scenario Sample Process").

For scene ``index`` of ``seed``: expand the parse tree; then, per attempt, draw every feature's
label top-down (dependent features after the features they depend on) and its value; choose a
dynamic model the objects allow, its variants, a relation and the roles; apply the constraints,
resampling non-criteria operands until all hold; place objects inside the domain without
overlaps; give every moved value the label it now falls in. A scene's random stream depends
only on (seed, index), so scene i is the same whatever N or the number of workers.
"""

from __future__ import annotations

import math

import numpy as np

from .compiler import Program
from .constraints import KINDS, holds
from .errors import SampleError
from .exprs import build, build_region, walk
from .functions import direction_in_band, v_angle, v_norm, v_normalize
from . import regions as R
from .scene import build_scene

MAX_ATTEMPTS = 200
MAX_PASSES = 6
REJECT_TRIES = 2
PLACE_TRIES = 25
MAX_DEPTH = 32
MAX_NODES = 10_000


class _Uniform:
    """U[0,1) doubles drawn from a numpy Generator in blocks (scalar calls are slow)."""

    __slots__ = ("rng", "buf", "i")

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.buf = rng.random(256).tolist()
        self.i = 0

    def __call__(self) -> float:
        i = self.i
        if i == 256:
            self.buf = self.rng.random(256).tolist()
            i = 0
        self.i = i + 1
        return self.buf[i]


class _Ctx:
    __slots__ = ("draw", "memo", "feats", "roles", "lets")

    def __init__(self, draw):
        self.draw = draw
        self.memo = None
        self.feats = {}
        self.roles = {}
        self.lets = {}


def _pick(cum, total, u) -> int:
    x = u * total
    for i, c in enumerate(cum):
        if x < c:
            return i
    return len(cum) - 1


def _cumulate(weights):
    cum, s = [], 0.0
    for w in weights:
        s += w
        cum.append(s)
    return cum, s


# ---- plans: the IR prepared for fast sampling ---------------------------------------------------
class _Label:
    __slots__ = ("name", "value", "region", "span")

    def __init__(self, lab):
        self.name = lab["name"]
        self.value = build(lab["expr"], memo=False)
        self.region = build_region(lab["expr"])
        if not any(n["k"] in ("feat", "ref", "let") for n in walk(lab["expr"])):
            fixed = self.region(None)  # the support reads nothing from the scene: compute it once
            self.region = lambda ctx: fixed
        self.span = lab["span"]


class _Feature:
    __slots__ = ("key", "attr", "name", "type", "given", "cases", "is_dir", "is_int", "plain")

    def __init__(self, f):
        self.key, self.attr, self.name, self.type, self.given = f["key"], f["attr"], f["name"], f["type"], f["given"]
        self.is_dir, self.is_int = f["type"] == "dir", f["type"] == "int"
        self.plain = not (self.is_dir or self.is_int)
        labels = [_Label(lab) for lab in f["labels"]]
        self.cases = {}
        for k, idxs in f["cases"].items():
            labs = [labels[i] for i in idxs]
            cum, total = _cumulate([f["labels"][i]["weight"] for i in idxs])
            self.cases[k] = (labs, cum, total)

    def case(self, obj):
        if self.given is None:
            return self.cases["*"]
        c = self.cases.get(obj.labels[self.given])
        return c if c is not None else self.cases["*"]

    def finish(self, v):
        if self.is_dir:
            return v_normalize(v)
        if self.is_int:
            return float(round(v))
        return v


class _NodePlan:
    def __init__(self, n):
        self.name = n["name"]
        self.static = n["static"]
        self.tags = n["tags"]
        self.binds = n["binds"]
        self.features = [_Feature(f) for f in n["features"]]
        self.by_key = {f.key: f for f in self.features}
        self.attrs = list(n["attributes"])
        self.frozen = {n["binds"][b] for b in ("velocity_value", "velocity_direction") if b in n["binds"]} \
            if n["static"] else set()
        self.pos_key = n["binds"].get("position")
        self.size_key = n["binds"].get("size")


class Obj:
    """One node instance of a scene's parse tree."""

    __slots__ = ("id", "symbol", "plan", "values", "labels", "is_object")

    def __init__(self, oid, plan: _NodePlan):
        self.id, self.symbol, self.plan = oid, plan.name, plan
        self.values: dict = {}
        self.labels: dict = {}
        self.is_object = plan.pos_key is not None and plan.size_key is not None


class _Op:
    __slots__ = ("fixed", "fn", "text", "role", "key", "comp", "const")

    def __init__(self, o):
        e = o["expr"]
        self.fixed, self.fn, self.text = o["fixed"], build(e), o["text"]
        self.const = e["k"] in ("num", "str")
        target = e["a"] if e["k"] == "comp" else e
        self.role = target.get("role") if target["k"] == "ref" and not o["fixed"] else None
        self.key = target.get("f") if self.role else None
        self.comp = e["i"] if e["k"] == "comp" and self.role else None


class _Constraint:
    __slots__ = ("kind", "span", "ops", "params", "model", "ir")

    def __init__(self, c, model):
        self.kind, self.span, self.params, self.model, self.ir = c["kind"], c["span"], c["params"], model, c
        self.ops = [_Op(o) for o in c["operands"]]


class _Block:
    def __init__(self, b, model):
        self.name, self.weight = b["name"], b["weight"]
        self.conds = b["conds"]
        self.roles = b["roles"]
        self.lets = [(l["name"], build(l["expr"])) for l in b["lets"]]
        self.constraints = [_Constraint(c, model) for c in b["constraints"]]
        self.variants = [_Block(v, model) for v in b["variants"]]
        self.vcum, self.vtotal = _cumulate([v.weight for v in self.variants])
        self.whens = [_Block(w, model) for w in b["whens"]]


class _Model:
    def __init__(self, name, dm):
        self.name = name
        self.span = dm["span"]
        self.block = _Block(dm["block"], name)
        self.relations = [_Block(r, name) for r in dm["relations"]]
        if not any(r.name == "none" for r in self.relations):
            self.relations.append(_Block({"name": "none", "weight": 1.0, "conds": [], "roles": [], "lets": [],
                                          "constraints": [], "variants": [], "whens": []}, name))


class Sampler:
    """Samples scenes from a compiled :class:`Program`; build once, call :meth:`sample` often."""

    def __init__(self, program: Program, *, max_attempts: int = MAX_ATTEMPTS, source: str | None = None):
        ir = program.ir
        self.program, self.ir, self.source = program, ir, source
        self.max_attempts = max_attempts
        self.plans = {k: _NodePlan(n) for k, n in ir["nodes"].items() if k in ir["symbols"]}
        # A private copy: the program's IR must stay exactly what its hash says.
        self.symbols = {k: {**s, "children": [{**c, "_cum": _cumulate(c["count"]["weights"])}
                                              for c in s["children"]]}
                        for k, s in ir["symbols"].items()}
        self.models = [_Model(k, dm) for k, dm in ir["dynamics"].items()]
        self.pools = {k: set(v["nodes"]) for k, v in ir["pools"].items()}
        self.dmin, self.dmax = tuple(ir["domain"]["min"]), tuple(ir["domain"]["max"])
        self.sim_rules = ir["simulators"]
        self._feasible_cache: dict = {}

    # ---- the parse tree --------------------------------------------------------------------------
    def _expand(self, draw):
        counters: dict[str, int] = {}
        objs: list[Obj] = []

        def visit(sym, depth):
            if depth > MAX_DEPTH or len(objs) > MAX_NODES:
                raise SampleError(f"the parse tree grew deeper than {MAX_DEPTH} levels or past {MAX_NODES} nodes "
                                  f"(at symbol '{sym}'): the grammar recurses too much")
            s = self.symbols[sym]
            k = counters.get(sym, 0)
            counters[sym] = k + 1
            node = {"id": f"{sym}_{k}" if s["node"] else f"{sym}#{k}", "symbol": sym}
            if s["node"]:
                obj = Obj(node["id"], self.plans[sym])
                objs.append(obj)
                node["_obj"] = obj
            kids = []
            for c in s["children"]:
                if s["op"] == "opt" and draw() >= c["prob"]:
                    continue
                cum, total = c["_cum"]
                n = c["count"]["values"][_pick(cum, total, draw())]
                for _ in range(n):
                    kids.append(visit(c["symbol"], depth + 1))
            node["children"] = kids
            return node

        return visit(self.ir["start"], 0), objs

    # ---- features --------------------------------------------------------------------------------
    def _sample_features(self, obj: Obj, ctx: _Ctx):
        ctx.feats = vals = obj.values
        labels = obj.labels
        draw = ctx.draw
        for f in obj.plan.features:
            if f.given is None:
                labs, cum, total = f.cases["*"]
            else:
                labs, cum, total = f.case(obj)
            if len(labs) > 1:
                x = draw() * total
                for lab, c in zip(labs, cum):
                    if x < c:
                        break
            else:
                lab = labs[0]
            labels[f.key] = lab.name
            v = lab.value(ctx)
            vals[f.key] = v if f.plain else f.finish(v)

    def _redraw(self, obj: Obj, f: _Feature, ctx: _Ctx):
        """A fresh value of feature f from the labels of its current case (label by weight)."""
        return self._redraw_labelled(obj, f, ctx)[1]

    def _redraw_labelled(self, obj: Obj, f: _Feature, ctx: _Ctx):
        """(label, value): a fresh draw of feature f from a label of its current case."""
        saved = ctx.feats, ctx.memo
        ctx.feats, ctx.memo = obj.values, None
        labs, cum, total = f.case(obj)
        lab = labs[_pick(cum, total, ctx.draw())]
        v = f.finish(lab.value(ctx))
        ctx.feats, ctx.memo = saved
        return lab.name, v

    def _hull(self, obj: Obj, f: _Feature, ctx: _Ctx):
        saved = ctx.feats
        ctx.feats = obj.values
        labs = f.case(obj)[0]
        h = R.hull([lab.region(ctx) for lab in labs])
        ctx.feats = saved
        return h

    # ---- one scene -------------------------------------------------------------------------------
    def sample(self, *, seed: int, index: int) -> dict:
        """Scene ``index`` of ``seed`` as a JSON-ready dict."""
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
        draw = _Uniform(rng)
        tree, objs = self._expand(draw)
        ctx = _Ctx(draw)
        failures: dict[str, list] = {}
        for attempt in range(1, self.max_attempts + 1):
            for o in objs:
                self._sample_features(o, ctx)
            result = self._dynamics(objs, ctx, failures)
            if result is not None:
                chosen, changed = result
                reassigned = self._relabel(objs, changed, ctx)
                return build_scene(self, tree=tree, objs=objs, chosen=chosen, ctx=ctx, seed=seed, index=index,
                                   attempts=attempt, reassigned=reassigned)
        raise self._exhausted(failures, seed, index)

    def _exhausted(self, failures, seed, index):
        if not failures:
            return SampleError(f"scene {index} (seed {seed}): no attempt succeeded")
        key, (n, span, why) = max(failures.items(), key=lambda kv: kv[1][0])
        from .span import Span
        file, line, col = _split_span(span)
        sp = Span(file=file, line=line, col=col, end_line=line, end_col=col + 1) if file else None
        return SampleError(f"scene {index} (seed {seed}): {key} failed in {n} of {self.max_attempts} attempts "
                           f"({why})", sp)

    # ---- dynamic model, roles, constraints ---------------------------------------------------------
    def _dynamics(self, objs, ctx, failures):
        draw = ctx.draw
        objects = [o for o in objs if o.is_object]
        feasible, rel_ok = self._feasible(objects)
        if not feasible:
            self._fail(failures, "choosing a dynamic model", None,
                       f"{len(objects)} object(s): no dynamic model has enough objects")
            return None
        model = feasible[min(len(feasible) - 1, int(draw() * len(feasible)))]
        variants: list[str] = []
        blocks = self._choose_variants(model.block, draw, variants)
        rels = rel_ok[model.name]
        cum, total = _cumulate([r.weight for r in rels])
        relation = rels[_pick(cum, total, draw())]
        roles = self._assign(model.block.roles + relation.roles, objects, draw)
        blocks += self._choose_variants(relation, draw, variants)
        active = self._with_whens(blocks, relation.name, set(variants))
        ctx.roles = roles
        ctx.memo = {}
        lets = {}
        for b in active:
            for name, fn in b.lets:
                lets[name] = fn
        ctx.lets = lets
        constraints = [c for b in active for c in b.constraints]
        changed: set = set()
        for _ in range(MAX_PASSES):
            clean = True
            for c in constraints:
                vals = [op.fn(ctx) for op in c.ops]
                if holds(c.kind, vals, [op.fixed for op in c.ops], c.params):
                    continue
                clean = False
                why = self._apply(c, vals, ctx, changed)
                if why is not None:
                    self._fail(failures, f"{c.kind} of {model.name}", c.span, why)
                    return None
            if clean:
                break
        else:
            for c in constraints:
                if not holds(c.kind, [op.fn(ctx) for op in c.ops], [op.fixed for op in c.ops], c.params):
                    self._fail(failures, f"{c.kind} of {model.name}", c.span,
                               "constraints kept undoing each other")
                    return None
        why = self._place(objects, set(roles.values()), ctx, changed)
        if why is not None:
            self._fail(failures, f"placing the objects of {model.name}", model.span, why)
            return None
        chosen = {"model": model, "variants": variants, "relation": relation.name, "roles": roles,
                  "constraints": constraints}
        return chosen, changed

    def _feasible(self, objects):
        """The models (and their relations) that this scene's objects can cast; cached by the mix of
        object kinds, which is all it depends on."""
        key = tuple(sorted(o.symbol for o in objects))
        hit = self._feasible_cache.get(key)
        if hit is None:
            models, rels = [], {}
            for m in self.models:
                if self._assign(m.block.roles, objects, None, dry=True) is None:
                    continue
                models.append(m)
                rels[m.name] = [r for r in m.relations
                                if self._assign(m.block.roles + r.roles, objects, None, dry=True) is not None]
            hit = self._feasible_cache[key] = (models, rels)
        return hit

    @staticmethod
    def _fail(failures, key, span, why):
        n = failures.get(key, (0, span, why))[0]
        failures[key] = (n + 1, span, why)

    def _choose_variants(self, block, draw, names):
        out = [block]
        if block.variants:
            v = block.variants[_pick(block.vcum, block.vtotal, draw())]
            names.append(v.name)
            out += self._choose_variants(v, draw, names)
        return out

    def _with_whens(self, blocks, relation, variants):
        out = []
        for b in blocks:
            out.append(b)
            for w in b.whens:
                if all(self._cond(c, relation, variants) for c in w.conds):
                    out += self._with_whens([w], relation, variants)
        return out

    @staticmethod
    def _cond(c, relation, variants):
        hit = relation == c["value"] if c["key"] == "relation" else c["value"] in variants
        return hit != c["negate"]

    def _assign(self, roles, objects, draw, dry=False):
        """Distinct objects for the roles, drawn at random; None if the scene has too few."""
        out = {}
        used = set()
        order = sorted(roles, key=lambda r: len(self.pools.get(r["pool"], ())))
        for r in order:
            pool = self.pools.get(r["pool"], set())
            cands = [o for o in objects if o.symbol in pool and o.id not in used]
            if not cands:
                return None
            o = cands[0] if dry else cands[min(len(cands) - 1, int(draw() * len(cands)))]
            used.add(o.id)
            out[r["name"]] = o
        return out

    # ---- applying one constraint -----------------------------------------------------------------
    def _apply(self, c: _Constraint, vals, ctx, changed) -> str | None:
        """Move the non-criteria operands so that c holds; a reason string if it cannot."""
        kind = KINDS[c.kind]
        fixed_vals = [v for v, op in zip(vals, c.ops) if op.role is None]
        if kind.family == "dir":
            return self._apply_dir(c, vals, ctx, changed)
        if len(fixed_vals) > 1 and not holds(c.kind, fixed_vals, [True] * len(fixed_vals), c.params):
            return "its fixed operands violate it"
        if c.kind == "eq":
            target = fixed_vals[0] if fixed_vals else vals[0]
            for op in c.ops:
                if op.role is not None:
                    why = self._set(op, target, ctx, changed)
                    if why:
                        return why
            return None
        ascending = c.kind in ("less", "less_eq")
        strict = c.kind in ("less", "larger")
        settled = [op.role is None for op in c.ops]
        cur = list(vals)
        for i, op in enumerate(c.ops):
            if op.role is None:
                continue
            lows = [cur[j] for j in range(len(cur)) if settled[j] and (j < i) == ascending]
            highs = [cur[j] for j in range(len(cur)) if settled[j] and (j > i) == ascending]
            new, why = self._resample_bounded(op, cur[i], lows, highs, strict, ctx)
            if why:
                return why
            if new is not cur[i]:
                why = self._set(op, new, ctx, changed)
                if why:
                    return why
                cur[i] = op.fn(ctx)
            settled[i] = True
        return None

    def _obj_feature(self, op, ctx):
        obj = ctx.roles[op.role]
        return obj, obj.plan.by_key[op.key]

    def _set(self, op, value, ctx, changed) -> str | None:
        obj, f = self._obj_feature(op, ctx)
        if f.key in obj.plan.frozen:
            cur = obj.values[f.key]
            newv = value if op.comp is None else _with(cur, op.comp, value)
            if newv != cur:
                return f"{obj.id} is static: its {f.key} cannot change"
            return None
        if op.comp is not None:
            value = _with(obj.values[f.key], op.comp, value)
        if isinstance(value, tuple) and not all(math.isfinite(x) for x in value) or \
                isinstance(value, float) and not math.isfinite(value):
            return f"the value for {obj.id}.{f.key} is not finite"
        obj.values[f.key] = f.finish(value) if f.is_dir else value
        changed.add((obj.id, f.key))
        return None

    def _resample_bounded(self, op, cur, lows, highs, strict, ctx):
        """A value within the bounds (componentwise for vectors): the current one if it fits, else
        a redraw from the feature's labels, else uniform within the bounds and the labels' hull."""
        vec = isinstance(cur, tuple)
        n = 3 if vec else 1
        lo = [max([(b[i] if vec else b) for b in lows], default=-math.inf) for i in range(n)]
        hi = [min([(b[i] if vec else b) for b in highs], default=math.inf) for i in range(n)]

        def fits(v):
            vs = v if vec else (v,)
            for x, a, b in zip(vs, lo, hi):
                if strict and not (a < x < b) and not (a == -math.inf and x < b) and not (b == math.inf and x > a):
                    return False
                if not strict and not (a - 1e-12 * max(1, abs(a)) <= x <= b + 1e-12 * max(1, abs(b))):
                    return False
            return True

        if fits(cur):
            return cur, None
        if any(a > b or (strict and a == b) for a, b in zip(lo, hi)):
            return cur, "no value lies between its bounds"
        obj, f = self._obj_feature(op, ctx)
        if f.key in obj.plan.frozen:
            return cur, f"{obj.id} is static: its {f.key} cannot change"
        for _ in range(REJECT_TRIES):
            v = self._redraw(obj, f, ctx)
            cand = v if op.comp is None else v[op.comp]
            if fits(cand):
                return cand, None
        h = self._hull(obj, f, ctx)
        if op.comp is not None:
            h = h.ivs[op.comp] if isinstance(h, R.Box) else None
        out = []
        for i in range(n):
            hv = (h.ivs[i] if isinstance(h, R.Box) else (h if isinstance(h, R.Interval) else R.EVERYTHING))
            a, b = max(lo[i], hv.lo), min(hi[i], hv.hi)
            x = (cur[i] if vec else cur)
            if (lo[i] < x < hi[i]) or (not strict and lo[i] <= x <= hi[i]):
                out.append(x)
                continue
            if not (a <= b) or math.isinf(a) or math.isinf(b):
                return cur, f"no label of {obj.id}.{f.key} reaches the bounds"
            out.append(a + (b - a) * ctx.draw())
        return (tuple(out) if vec else out[0]), None

    def _apply_dir(self, c, vals, ctx, changed) -> str | None:
        crit = [v for v, op in zip(vals, c.ops) if op.fixed or op.role is None]
        for v in crit:
            if not (v_norm(v) > 0.0) or not all(math.isfinite(x) for x in v):
                return "a fixed direction is the zero vector"
        if c.kind == "similar_dir":
            theta = c.params["angle"]
            for a in range(len(crit)):
                for b in range(a + 1, len(crit)):
                    if not v_angle(crit[a], crit[b]) <= theta:
                        return "its fixed directions are further apart than its angle"
        for v, op in zip(vals, c.ops):
            if op.role is None:
                continue
            obj, f = self._obj_feature(op, ctx)
            mag = 1.0 if f.is_dir else v_norm(v)
            if c.kind == "same_dir" or c.kind == "oppo_dir":
                d = v_normalize(crit[0])
                if c.kind == "oppo_dir":
                    d = (-d[0], -d[1], -d[2])
            else:
                if all(v_angle(v, k) <= theta for k in crit):
                    continue
                d = None
                for _ in range(REJECT_TRIES):
                    cand = self._redraw(obj, f, ctx)
                    if all(v_angle(cand, k) <= theta for k in crit):
                        d = v_normalize(cand)
                        break
                for _ in range(4 * REJECT_TRIES):
                    if d is not None:
                        break
                    cand = direction_in_band(ctx.draw, crit[0], 0.0, theta * 0.999)
                    if all(v_angle(cand, k) <= theta for k in crit):
                        d = cand
                if d is None:
                    return "no direction is within its angle of every fixed direction"
            why = self._set(op, (d[0] * mag, d[1] * mag, d[2] * mag), ctx, changed)
            if why:
                return why
        return None

    # ---- placement -------------------------------------------------------------------------------
    def _place(self, objects, anchored, ctx, changed) -> str | None:
        placed = []
        for o in objects:
            if o in anchored:
                why = self._fits(o, placed)
                if why:
                    return why
                placed.append(o)
        for o in objects:
            if o in anchored:
                continue
            if self._fits(o, placed) is None:
                placed.append(o)
                continue
            f = o.plan.by_key[o.plan.pos_key]
            for _ in range(PLACE_TRIES):
                o.labels[f.key], o.values[f.key] = self._redraw_labelled(o, f, ctx)
                if self._fits(o, placed) is None:
                    break
            else:
                return f"no free spot for {o.id}"
            placed.append(o)
        return None

    def _fits(self, o, placed) -> str | None:
        p, s = o.values[o.plan.pos_key], o.values[o.plan.size_key]
        eps = 1e-9
        for i in range(3):
            if p[i] - s[i] * 0.5 < self.dmin[i] - eps or p[i] + s[i] * 0.5 > self.dmax[i] + eps:
                return f"{o.id} leaves the domain"
        for q in placed:
            pq, sq = q.values[q.plan.pos_key], q.values[q.plan.size_key]
            if all(abs(p[i] - pq[i]) < (s[i] + sq[i]) * 0.5 - eps for i in range(3)):
                return f"{o.id} overlaps {q.id}"
        return None

    # ---- labels for moved values ---------------------------------------------------------------------
    def _relabel(self, objs, changed, ctx):
        by_id = {o.id: o for o in objs}
        out = []
        for oid, key in sorted(changed):
            o = by_id[oid]
            f = o.plan.by_key[key]
            ctx.feats = o.values
            labs = f.case(o)[0]
            v = o.values[key]
            cur = o.labels[key]
            if any(lab.name == cur and lab.region(ctx).contains(v) for lab in labs):
                continue
            regions = [(lab.name, lab.region(ctx)) for lab in labs]
            inside = [n for n, r in regions if r.contains(v)]
            new = inside[0] if inside else min(regions, key=lambda nr: nr[1].distance(v))[0]
            if new != cur:
                o.labels[key] = new
                out.append({"object": oid, "feature": key, "from": cur, "to": new})
        return out


def _with(vec, i, x):
    v = list(vec)
    v[i] = x
    return tuple(v)


def _split_span(s):
    if not s:
        return None, 0, 0
    parts = s.rsplit(":", 2)
    try:
        return parts[0], int(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        return None, 0, 0


def sample(program: Program, *, seed: int, index: int, source: str | None = None) -> dict:
    """Scene ``index`` of ``seed`` (see :class:`Sampler` to sample many)."""
    return Sampler(program, source=source).sample(seed=seed, index=index)
