"""Applying constraints: moving non-criteria operands until a constraint holds, placing objects
inside the domain without overlaps, relabelling moved values (a mixin of :class:`~tpadsl.sampler.core.Sampler`)."""

from __future__ import annotations

import math


from ..constraints import KINDS, holds
from ..functions import direction_in_band, v_angle, v_norm, v_normalize
from .. import regions as R
from .draws import _with
from .plans import _Constraint

REJECT_TRIES = 2
PLACE_TRIES = 25


class ConstraintSolver:
    """The constraint-application steps of the sampler (uses its ``domain``, ``pools``, ...)."""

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
