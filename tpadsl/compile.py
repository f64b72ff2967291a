"""The compiler: .tpa files -> a checked, versioned JSON IR (:class:`Program`).

Passes, each collecting errors rather than stopping at the first: load and merge files
(:mod:`tpadsl.loader`), constants, nodes (inheritance, attributes, features, dependencies),
productions (names, counts, termination, reachability), dynamic models (:mod:`tpadsl.dynamics`),
lexicon, simulator families. The IR is data: the sampler reads nothing else.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from dataclasses import dataclass, field

from . import __version__, ast
from .errors import (ErrorSink, TpaCycleError, TpaError, TpaNameError, TpaTypeError, TpaUnsatisfiableError,
                     did_you_mean)
from .exprs import Scope, is_random, resolve, walk
from .loader import Definitions, Loader, lookup
from .span import Span

IR_VERSION = 1
FEATURE_TYPES = {"real": "real", "int": "real", "vec3": "vec3", "dir": "vec3", "symbol": "str"}
POOL_TAGS = ("target", "collision")
NODE_TAGS = {"abstract", "target", "collision", "static", "environment", "render"}
DEFAULT_COUNTS = {"+": (1, 3), "*": (0, 2), "?": (0, 1), None: (1, 1)}
MAX_COUNT = 1000  # most children of one kind a production may make (a bound on memory, not on physics)


@dataclass(frozen=True, slots=True, kw_only=True)
class Program:
    """A compiled grammar: the IR (JSON data) and its content hash."""

    ir: dict
    hash: str
    sources: dict = field(default_factory=dict, compare=False, repr=False)

    def to_json(self, *, indent: int | None = 1) -> str:
        return json.dumps(encode_ir(self.ir), indent=indent, ensure_ascii=False, allow_nan=False) + "\n"

    @classmethod
    def from_ir(cls, ir: dict) -> "Program":
        from .errors import SceneFormatError
        if not isinstance(ir, dict) or ir.get("format") != "tpadsl.ir":
            raise SceneFormatError("not a tpadsl IR file")
        if ir.get("ir_version") != IR_VERSION:
            raise SceneFormatError(f"IR version {ir.get('ir_version')} is not supported (this tool reads {IR_VERSION})")
        ir = decode_ir(ir)
        h = ir_hash(ir)
        if ir.get("hash") != h:
            raise SceneFormatError("IR content hash does not match: the file was edited or is corrupt")
        return cls(ir=ir, hash=h)


def encode_nonfinite(v):
    """JSON has no infinity: ±inf is written as the strings "inf" / "-inf"."""
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (list, tuple)):
        return [encode_nonfinite(x) for x in v]
    return v


def decode_nonfinite(v):
    if v == "inf" or v == "-inf":
        return float(v)
    if isinstance(v, list):
        return [decode_nonfinite(x) for x in v]
    return v


def _map_ir(ir: dict, f) -> dict:
    def walk(x):
        if isinstance(x, dict):
            if x.get("k") == "num":
                return {**x, "v": f(x["v"])}
            return {k: walk(v) for k, v in x.items()}
        if isinstance(x, list):
            return [walk(v) for v in x]
        return x
    out = walk(ir)
    if "constants" in out:
        out["constants"] = {k: f(v) for k, v in ir["constants"].items()}
    return out


def encode_ir(ir: dict) -> dict:
    return _map_ir(ir, encode_nonfinite)


def decode_ir(ir: dict) -> dict:
    return _map_ir(ir, decode_nonfinite)


def ir_hash(ir: dict) -> str:
    body = {k: v for k, v in encode_ir(ir).items() if k != "hash"}
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode()
    return "sha256:" + hashlib.sha256(blob).hexdigest()


def compile_file(path, *, search_path=None) -> Program:
    """Compile a .tpa file (and what it imports)."""
    sink = ErrorSink()
    loader = Loader(search_path=search_path, sink=sink)
    try:
        loader.load_file(path)
    except TpaError as e:
        raise _with_sources(e, loader.defs.sources)
    return _compile(loader.defs, sink)


def compile_source(text: str, *, filename: str = "<string>", search_path=None) -> Program:
    """Compile .tpa source text."""
    sink = ErrorSink()
    loader = Loader(search_path=search_path, sink=sink)
    try:
        loader.load_text(text, filename=filename)
    except TpaError as e:
        raise _with_sources(e, loader.defs.sources)
    return _compile(loader.defs, sink)


def _with_sources(e: TpaError, sources: dict) -> TpaError:
    """Attach the compiled texts, so that ``render()`` quotes them rather than what is on disk now."""
    for part in [e] + list(getattr(e, "errors", ())):
        part.sources = dict(sources)
    return e


def _compile(defs: Definitions, sink: ErrorSink) -> Program:
    try:
        c = _Compiler(defs, sink)
        ir = c.run()
    except TpaError as e:
        sink.add(e)
        ir = None
    try:
        sink.raise_if_any()
    except TpaError as e:
        raise _with_sources(e, defs.sources)
    ir["hash"] = ir_hash(ir)
    return Program(ir=ir, hash=ir["hash"], sources=dict(defs.sources))


# ---- node information during compilation --------------------------------------------------------
@dataclass(slots=True)
class FeatDef:
    key: str
    attr: str
    decl: ast.Feature
    labels: list  # ast.Label, for non-dependent features
    cases: list  # ast.Case, for dependent features
    prefix: str


@dataclass(slots=True)
class NodeInfo:
    name: str
    decl: ast.NodeDecl
    prefix: str
    tags: set
    parent: str | None
    attrs: dict = field(default_factory=dict)  # attr -> {"title": str|None, "features": {name: FeatDef}}
    binds: dict = field(default_factory=dict)  # name -> (key, span)

    def features(self):
        for a in self.attrs.values():
            yield from a["features"].values()

    def feature(self, key):
        attr, _, name = key.partition(".")
        return self.attrs.get(attr, {}).get("features", {}).get(name)

    def find(self, parts):
        """(key, type, parts used) for a feature reference written from inside or about this node."""
        if not parts:
            return None
        if len(parts) >= 2 and parts[0] in self.attrs and parts[1] in self.attrs[parts[0]]["features"]:
            f = self.attrs[parts[0]]["features"][parts[1]]
            return f.key, FEATURE_TYPES.get(f.decl.type, "real"), 2
        if parts[0] in self.binds:
            key = self.binds[parts[0]][0]
            f = self.feature(key)
            if f is not None:
                return key, FEATURE_TYPES.get(f.decl.type, "real"), 1
        hits = [f for f in self.features() if f.decl.name == parts[0]]
        if len(hits) == 1:
            return hits[0].key, FEATURE_TYPES.get(hits[0].decl.type, "real"), 1
        if len(hits) > 1:
            raise _Ambiguous([h.key for h in hits])
        return None

    def names(self):
        out = list(self.binds)
        for f in self.features():
            out += [f.decl.name, f.key]
        return out


class _Ambiguous(Exception):
    def __init__(self, keys):
        self.keys = keys


class _Compiler:
    def __init__(self, defs: Definitions, sink: ErrorSink):
        self.d = defs
        self.sink = sink
        self.consts: dict[str, dict] = {}
        self.nodes: dict[str, NodeInfo] = {}
        self._flattening: list[str] = []
        # False once a symbol of the productions is unknown: reachability and object counts are
        # then unreliable, and the checks built on them would only repeat that error.
        self.symbols_complete = True

    # ------------------------------------------------------------------------------------------
    def run(self) -> dict:
        self._constants()
        for name in self.d.nodes:
            self._flatten(name)
        self._feature_extensions()
        node_ir = {name: self._node_ir(info) for name, info in self.nodes.items()}
        start, symbols, counts = self._productions()
        pools = self._pools(counts)
        domain = self._domain()
        from .dynamics import compile_dynamics
        dynamics = compile_dynamics(self, pools)
        lexicon = self._lexicon(dynamics)
        simulators = self._simulators()
        g = self.d.grammar
        return {
            "format": "tpadsl.ir",
            "ir_version": IR_VERSION,
            "tool_version": __version__,
            "grammar": {"name": g.name if g else None, "version": g.version if g else None},
            "sources": list(self.d.files),
            "start": start,
            "domain": domain,
            "constants": {k: v["v"] for k, v in self.consts.items()},
            "symbols": symbols,
            "nodes": {k: v for k, v in node_ir.items() if k in symbols or "abstract" in v["tags"]},
            "pools": pools,
            "dynamics": dynamics,
            "lexicon": lexicon,
            "simulators": simulators,
        }

    # ---- constants ---------------------------------------------------------------------------------
    def _constants(self):
        pending = dict(self.d.consts)
        state: dict[str, str] = {}

        def const_scope(prefix):
            return _ConstScope(self, prefix, pending, state, visit)

        def visit(key):
            if state.get(key) == "done":
                return
            df = pending[key]
            if state.get(key) == "busy":
                self.sink.add(TpaCycleError(f"constant '{key}' is defined in terms of itself", df.node.span))
                self.consts[key] = {"k": "num", "v": 0.0, "t": "real"}
                state[key] = "done"
                return
            state[key] = "busy"
            scope = Scope(consts=const_scope(df.prefix), allow_random=False, where="constant")
            e = resolve(df.node.expr, scope, self.sink)
            if e is not None and e["k"] not in ("num", "str"):
                self.sink.add(TpaTypeError(f"constant '{key}' must have a fixed value", df.node.expr.span))
                e = None
            self.consts[key] = e or {"k": "num", "v": 0.0, "t": "real"}
            state[key] = "done"

        for key in pending:
            visit(key)

    def const_scope(self, prefix: str) -> dict:
        """Constants visible from a definition in namespace ``prefix`` (short names first)."""
        if not prefix:
            return self.consts
        out = dict(self.consts)
        for k, v in self.consts.items():
            if k.startswith(prefix):
                out[k[len(prefix):]] = v
        return out

    # ---- nodes -------------------------------------------------------------------------------------
    def _flatten(self, name: str) -> NodeInfo | None:
        if name in self.nodes:
            return self.nodes[name]
        df = self.d.nodes.get(name)
        if df is None:
            return None
        decl: ast.NodeDecl = df.node
        if name in self._flattening:
            chain = " -> ".join(self._flattening[self._flattening.index(name):] + [name])
            self.sink.add(TpaCycleError(f"node inheritance cycle: {chain}", decl.name.span))
            return None
        self._flattening.append(name)
        try:
            info = NodeInfo(name=name, decl=decl, prefix=df.prefix, tags=set(decl.tags), parent=None)
            for t in decl.tags:
                if t not in NODE_TAGS:
                    self.sink.add(TpaNameError(f"unknown node tag '{t}'", decl.span,
                                               hint=did_you_mean(t, NODE_TAGS) or f"tags: {', '.join(sorted(NODE_TAGS))}"))
            if decl.parent is not None:
                pkey = lookup(self.d.nodes, str(decl.parent), df.prefix)
                if pkey is None:
                    self.sink.add(TpaNameError(f"unknown parent node '{decl.parent}'", decl.parent.span,
                                               hint=did_you_mean(str(decl.parent), self.d.nodes)))
                else:
                    parent = self._flatten(pkey)
                    if parent is not None:
                        info.parent = pkey
                        # FeatDefs are copied, their declarations shared: `extend feature` on a parent
                        # reaches every node that inherits the same declaration.
                        info.attrs = {a: {"title": v["title"],
                                          "features": {k: copy.copy(fd) for k, fd in v["features"].items()}}
                                      for a, v in parent.attrs.items()}
                        info.binds = dict(parent.binds)
                        inherited = parent.tags - {"abstract", "target", "collision", "static"}
                        info.tags |= inherited
                        if "collision" not in info.tags and "target" not in info.tags:
                            info.tags |= parent.tags & {"target", "collision"}
            # Attributes and removals first, so that a bind may name a feature declared below it.
            steps = [(item, df.prefix) for item in decl.items]
            steps += [(item, prefix) for ext, prefix in df.extends for item in ext.items]
            for item, prefix in sorted(steps, key=lambda s: isinstance(s[0], ast.Bind)):
                self._node_item(info, item, prefix)
            self.nodes[name] = info
            return info
        finally:
            self._flattening.pop()

    def _node_item(self, info: NodeInfo, item, prefix: str):
        if isinstance(item, ast.Attribute):
            slot = info.attrs.setdefault(item.name, {"title": item.title, "features": {}})
            if item.title:
                slot["title"] = item.title
            for f in item.features:
                exists = f.name in slot["features"]
                if exists and not f.override:
                    prev = slot["features"][f.name].decl.span
                    self.sink.add(TpaNameError(f"feature '{item.name}.{f.name}' is already defined (at {prev})",
                                               f.span, hint="write 'override feature' to replace it"))
                    continue
                if f.override and not exists:
                    self.sink.add(TpaNameError(f"override of unknown feature '{item.name}.{f.name}'", f.span,
                                               hint=did_you_mean(f.name, [g.decl.name for g in info.features()])))
                slot["features"][f.name] = FeatDef(key=f"{item.name}.{f.name}", attr=item.name, decl=f,
                                                   labels=list(f.labels), cases=list(f.cases), prefix=prefix)
        elif isinstance(item, ast.Bind):
            info.binds[item.name] = (self._bind_target(info, item.target), item.target.span)
        elif isinstance(item, ast.Remove):
            for p in item.paths:
                hit = self._find_path(info, p)
                if hit is None:
                    continue
                del info.attrs[hit.attr]["features"][hit.decl.name]
                if not info.attrs[hit.attr]["features"]:
                    del info.attrs[hit.attr]
                for b, (key, _) in list(info.binds.items()):
                    if key == hit.key:
                        del info.binds[b]

    def _find_path(self, info: NodeInfo, p: ast.Path) -> FeatDef | None:
        try:
            hit = info.find(list(p.parts))
        except _Ambiguous as a:
            self.sink.add(TpaNameError(f"'{p}' is ambiguous in node {info.name}: {', '.join(a.keys)}", p.span))
            return None
        if hit is None or hit[2] != len(p.parts):
            self.sink.add(TpaNameError(f"node {info.name} has no feature '{p}'", p.span,
                                       hint=did_you_mean(str(p), info.names())))
            return None
        return info.feature(hit[0])

    def _bind_target(self, info: NodeInfo, p: ast.Path) -> str:
        f = self._find_path(info, p)
        return f.key if f else str(p)

    def _feature_extensions(self):
        for ext, prefix in self.d.feature_exts:
            parts = list(ext.path.parts)
            nkey, rest = self._node_of_path(parts, prefix)
            if nkey is None:
                self.sink.add(self._bad_feature_path("extend feature", ext.path, prefix))
                continue
            sub = ast.Path(span=ext.path.span, parts=tuple(rest))
            f = self._find_path(self.nodes[nkey], sub)
            if f is None:
                continue
            # The extension applies to the node and to every node inheriting the same definition.
            for info in self.nodes.values():
                g = info.feature(f.key)
                if g is not None and g.decl is f.decl:
                    if ext.labels and g.cases:
                        self.sink.add(TpaTypeError(f"feature '{f.key}' depends on another feature: extend it with "
                                                   "'when LABEL {{ ... }}' blocks", ext.span))
                    g.labels = g.labels + list(ext.labels)
                    g.cases = g.cases + list(ext.cases)

    def _node_ir(self, info: NodeInfo) -> dict:
        feats = list(info.features())
        deps: dict[str, list[str]] = {}
        out: dict[str, dict] = {}
        for f in feats:
            fir, fdeps = self._feature_ir(info, f)
            out[f.key], deps[f.key] = fir, fdeps
        order = self._topo(info, feats, deps)
        static = "static" in info.tags
        if static and "velocity_value" in info.binds:
            key = info.binds["velocity_value"][0]
            f = out.get(key)
            if f and any(lab["expr"] != {"k": "num", "v": 0.0, "t": "real"} for lab in f["labels"]):
                self.sink.add(TpaUnsatisfiableError(
                    f"node {info.name} is static, but its velocity feature '{key}' has a non-zero label",
                    info.feature(key).decl.span, hint="give it a single label '= 0'"))
        return {
            "name": info.name,
            "span": str(info.decl.span),
            "parent": info.parent,
            "tags": sorted(info.tags),
            "static": static,
            "binds": {k: v[0] for k, v in sorted(info.binds.items())},
            "attributes": {a: {"title": v["title"]} for a, v in info.attrs.items()},
            "features": [out[k] for k in order],
        }

    def _feature_ir(self, info: NodeInfo, f: FeatDef):
        d = f.decl
        deps: list[str] = []
        if d.type not in FEATURE_TYPES:
            self.sink.add(TpaTypeError(f"unknown feature type '{d.type}'", d.type_span,
                                       hint=did_you_mean(d.type, FEATURE_TYPES) or "types: " + ", ".join(FEATURE_TYPES)))
        want = FEATURE_TYPES.get(d.type, "real")
        given = None
        parent_labels: list[str] = []
        if d.given is not None:
            pf = self._find_path(info, d.given)
            if pf is not None:
                given = pf.key
                deps.append(pf.key)
                parent_labels = _label_names(pf)
        if given is None and d.given is None and f.cases:
            self.sink.add(TpaTypeError(f"feature '{f.key}' has 'when' blocks but no 'given'", f.cases[0].span))
        if d.given is not None and f.labels and not f.cases:
            self.sink.add(TpaTypeError(f"feature '{f.key}' depends on '{d.given}': put its labels in "
                                       "'when LABEL { ... }' blocks", f.labels[0].span))
        scope = Scope(consts=self.const_scope(f.prefix), features=lambda parts: self._local(info, parts, f),
                      feature_names=info.names, where="feature value")
        labels, cases = [], {}
        bad_case = False
        groups = [(None, f.labels)] if not f.cases else [(c, c.labels) for c in f.cases]
        for case, labs in groups:
            idxs, seen = [], {}
            for lab in labs:
                if lab.name in seen:
                    self.sink.add(TpaNameError(f"label '{lab.name}' appears twice in feature '{f.key}' "
                                               f"(first at {seen[lab.name]})", lab.span))
                    continue
                seen[lab.name] = lab.span
                e = resolve(lab.expr, scope, self.sink)
                if e is not None:
                    if e["t"] != want:
                        self.sink.add(TpaTypeError(f"label '{lab.name}' of {d.type} feature '{f.key}' has a "
                                                   f"{e['t']} value", lab.expr.span))
                    if e["k"] == "num" and not all(math.isfinite(x) for x in _flat(e["v"])):
                        self.sink.add(TpaTypeError(f"label '{lab.name}' has an infinite value", lab.expr.span))
                    if not lab.draw and is_random(e):
                        self.sink.add(TpaTypeError(f"label '{lab.name}' uses '=' but its value is random",
                                                   lab.expr.span, hint="write '~' to draw from a distribution"))
                    deps += [n["f"] for n in walk(e) if n["k"] == "feat"]
                w = 1.0 if lab.weight is None else lab.weight
                if not math.isfinite(w) or w < 0:
                    self.sink.add(TpaTypeError("a label weight must be a finite, non-negative number", lab.span))
                idxs.append(len(labels))
                labels.append({"name": lab.name, "weight": w, "expr": e, "span": str(lab.span)})
            anchor = case.span if case else d.span
            if not idxs:
                self.sink.add(TpaUnsatisfiableError(f"feature '{f.key}' has no labels", anchor))
            elif sum(labels[i]["weight"] for i in idxs) <= 0:
                self.sink.add(TpaUnsatisfiableError(f"the label weights of feature '{f.key}' sum to zero", anchor))
            keys = ["*"] if case is None or case.parents is None else list(case.parents)
            for k in keys:
                if k != "*" and parent_labels and k not in parent_labels:
                    bad_case = True
                    self.sink.add(TpaNameError(f"'{k}' is not a label of '{given}'", self._word_span(case.span, k),
                                               hint=did_you_mean(k, parent_labels)))
                if k in cases:
                    self.sink.add(TpaNameError(f"label '{k}' of '{given}' has two 'when' blocks",
                                               self._word_span(case.span, k)))
                cases[k] = idxs
        # A misspelt 'when' label would also leave its parent label uncovered: report it once.
        if given is not None and "*" not in cases and not bad_case:
            missing = [p for p in parent_labels if p not in cases]
            if missing:
                self.sink.add(TpaUnsatisfiableError(
                    f"feature '{f.key}' gives no labels when '{given}' is {', '.join(missing)}", d.span,
                    hint="add 'when " + ", ".join(missing) + " { ... }' or an 'else' block"))
        fir = {"key": f.key, "attr": f.attr, "name": d.name, "title": d.title, "type": d.type, "unit": d.unit,
               "given": given, "span": str(d.span), "labels": labels, "cases": cases}
        return fir, deps

    def _word_span(self, span, word: str):
        """The span of the first whole ``word`` after the keyword that starts ``span`` (``when A, B``)."""
        text = self.d.sources.get(span.file)
        if text is None:
            return span
        lines = text.splitlines()
        for ln in range(span.line, min(span.end_line, len(lines)) + 1):
            start = 0
            if ln == span.line:
                kw = re.compile(r"\w*").match(lines[ln - 1], span.col - 1)
                start = kw.end() if kw else span.col - 1
            m = re.compile(rf"\b{re.escape(word)}\b").search(lines[ln - 1], start)
            if m:
                return Span(file=span.file, line=ln, col=m.start() + 1, end_line=ln, end_col=m.end() + 1)
        return span

    def _local(self, info: NodeInfo, parts, f: FeatDef):
        try:
            return info.find(parts)
        except _Ambiguous as a:
            raise TpaNameError(f"'{parts[0]}' is ambiguous in node {info.name}: {', '.join(a.keys)}", f.decl.span)

    def _topo(self, info: NodeInfo, feats, deps) -> list[str]:
        order, state = [], {}
        spans = {f.key: f.decl.span for f in feats}

        def visit(k, path):
            if state.get(k) == 2:
                return
            if state.get(k) == 1:
                cyc = path[path.index(k):] + [k]
                self.sink.add(TpaCycleError(f"features of node {info.name} depend on each other in a cycle: "
                                            + " -> ".join(cyc), spans[cyc[0]]))
                return
            state[k] = 1
            for dk in deps.get(k, ()):
                if dk in deps and dk != k:
                    visit(dk, path + [k])
                elif dk == k:
                    self.sink.add(TpaCycleError(f"feature '{k}' of node {info.name} depends on itself", spans[k]))
            state[k] = 2
            order.append(k)

        for f in feats:
            visit(f.key, [])
        return order

    # ---- productions -------------------------------------------------------------------------------
    def _productions(self):
        d = self.d
        if d.start is not None:
            st, prefix = d.start
            start = lookup(d.productions, str(st.symbol), prefix) or lookup(self.nodes, str(st.symbol), prefix)
            if start is None:
                self.sink.add(TpaNameError(f"unknown start symbol '{st.symbol}'", st.symbol.span,
                                           hint=did_you_mean(str(st.symbol), list(d.productions) + list(self.nodes))))
                self.symbols_complete = False
                for key, df in d.productions.items():  # still report the productions' own errors
                    self._production_ir(key, df)
                return None, {}, {}
        elif d.productions:
            start = next(iter(d.productions))
        else:
            top = self.d.files[0] if self.d.files else "<string>"
            raise TpaUnsatisfiableError("the grammar has no productions and no start symbol",
                                        Span(file=top, line=1, col=1, end_line=1, end_col=1))
        prods = {}
        for key, df in d.productions.items():
            prods[key] = self._production_ir(key, df)
        symbols: dict[str, dict] = {}
        todo = [start]
        while todo:
            s = todo.pop()
            if s in symbols:
                continue
            p = prods.get(s)
            symbols[s] = {"node": s if s in self.nodes and "abstract" not in self.nodes[s].tags else None,
                          "op": p["op"] if p else None, "children": p["children"] if p else [],
                          "span": p["span"] if p else (str(self.nodes[s].decl.span) if s in self.nodes else None)}
            if s in self.nodes and "abstract" in self.nodes[s].tags:
                self.sink.add(TpaTypeError(f"node {s} is abstract and cannot be produced",
                                           self._use_span(s, prods)))
            todo += [c["symbol"] for c in symbols[s]["children"]]
        if not self.symbols_complete:
            self._termination(symbols, prods, start)
            return start, symbols, {}
        for key, p in prods.items():
            if key not in symbols:
                self.sink.add(TpaUnsatisfiableError(f"production '{key}' is unreachable from the start symbol "
                                                    f"'{start}'", d.productions[key].node.lhs.span))
        for name, info in self.nodes.items():
            if name not in symbols and "abstract" not in info.tags and not any(
                    n.parent == name for n in self.nodes.values()):
                self.sink.add(TpaUnsatisfiableError(f"node {name} is never produced from the start symbol "
                                                    f"'{start}'", info.decl.name.span,
                                                    hint="use it in a production or tag it [abstract]"))
        self._termination(symbols, prods, start)
        counts = self._max_counts(start, symbols)
        return start, symbols, counts

    def _use_span(self, sym, prods):
        for key, df in self.d.productions.items():
            for t in df.node.terms:
                if lookup(self.d.productions, str(t.symbol), df.prefix) == sym or str(t.symbol) == sym:
                    return t.symbol.span
        return self.d.start[0].symbol.span if self.d.start else None

    def _production_ir(self, key, df):
        p: ast.Production = df.node
        ops = set(p.ops)
        if len(ops) > 1:
            self.sink.add(TpaTypeError("a production mixes '⊕' and '⊙': split it into two productions",
                                       p.op_spans[list(p.ops).index("opt")]))
        op = p.ops[0] if p.ops else "all"
        children = []
        for t in p.terms:
            sym = lookup(self.d.productions, str(t.symbol), df.prefix) or lookup(self.nodes, str(t.symbol), df.prefix)
            if sym is None:
                self.sink.add(TpaNameError(f"unknown symbol '{t.symbol}'", t.symbol.span,
                                           hint=did_you_mean(str(t.symbol), list(self.d.productions) + list(self.nodes))))
                self.symbols_complete = False
                continue
            children.append({"symbol": sym, "repeat": t.repeat, "count": self._count(t),
                             "prob": (t.prob if t.prob is not None else 0.5) if op == "opt" else None,
                             "span": str(t.span)})
            if t.prob is not None and not 0.0 <= t.prob <= 1.0:
                self.sink.add(TpaTypeError(f"an inclusion probability must be in [0, 1], got {t.prob:g}", t.span))
            if t.prob is not None and op != "opt":
                self.sink.add(TpaTypeError("'@p' (inclusion probability) applies to children joined by '⊙'", t.span))
        return {"op": op, "children": children, "span": str(p.span)}

    def _count(self, t: ast.ProdTerm):
        c = t.count
        if c is None:
            lo, hi = DEFAULT_COUNTS[t.repeat]
            return {"values": list(range(lo, hi + 1)), "weights": [1.0] * (hi - lo + 1)}
        if t.repeat is None or t.repeat == "?":
            self.sink.add(TpaTypeError("a count '[..]' needs '+' or '*' after the symbol", c.span))
        big = max([n for n, _ in c.weights] if c.weights else [c.lo, c.hi])
        if big > MAX_COUNT:
            self.sink.add(TpaTypeError(f"a count of {big} is too large: at most {MAX_COUNT}", c.span))
            self.symbols_complete = False
            return {"values": [1], "weights": [1.0]}
        if c.weights:
            values = [n for n, _ in c.weights]
            weights = [w for _, w in c.weights]
            if len(set(values)) != len(values):
                self.sink.add(TpaTypeError("a count appears twice", c.span))
            if not all(math.isfinite(w) and w >= 0 for w in weights) or sum(weights) <= 0:
                self.sink.add(TpaTypeError("count weights must be finite, non-negative and not all zero", c.span))
                self.symbols_complete = False
        else:
            if c.lo > c.hi:
                self.sink.add(TpaUnsatisfiableError(f"empty count range [{c.lo}..{c.hi}]", c.span))
                self.symbols_complete = False
            values = list(range(c.lo, c.hi + 1))
            weights = [1.0] * len(values)
        if t.repeat == "+" and values and min(v for v, w in zip(values, weights) if w > 0 or True) == 0:
            self.sink.add(TpaUnsatisfiableError("'+' means one or more, but the count allows zero", c.span,
                                       hint="write '*' for zero or more"))
        return {"values": values, "weights": weights}

    def _termination(self, symbols, prods, start):
        # A symbol finishes if it is a leaf, or every child it must produce finishes.
        done = {s for s in symbols if s not in prods}
        changed = True
        while changed:
            changed = False
            for s, p in prods.items():
                if s in done or s not in symbols:
                    continue
                ok = True
                for c in p["children"]:
                    must = p["op"] == "all" and min(c["count"]["values"] or [0]) > 0
                    if must and c["symbol"] not in done:
                        ok = False
                if ok:
                    done.add(s)
                    changed = True
        for s in symbols:
            if s not in done:
                self.sink.add(TpaUnsatisfiableError(f"production '{s}' can never finish: it always expands to "
                                                    "itself", self.d.productions[s].node.lhs.span,
                                                    hint="make the recursive child optional ('*', '?' or '⊙')"))

    def _max_counts(self, start, symbols):
        """Largest number of instances of each node one scene can hold (inf under recursion)."""
        memo: dict[str, dict] = {}

        def visit(s, stack):
            if s in stack:
                return {n: math.inf for n in _reach(s, symbols) if symbols[n]["node"]}
            if s in memo:
                return memo[s]
            out: dict[str, float] = {}
            if symbols[s]["node"]:
                out[s] = 1
            for c in symbols[s]["children"]:
                k = max(c["count"]["values"] or [0])
                for n, m in visit(c["symbol"], stack | {s}).items():
                    out[n] = out.get(n, 0) + m * k
            memo[s] = out
            return out

        return visit(start, frozenset()) if start in symbols else {}

    def _pools(self, counts):
        pools = {}
        for tag in POOL_TAGS:
            members = [n for n, i in self.nodes.items() if tag in i.tags and "abstract" not in i.tags]
            pools[tag] = {"nodes": members, "max": _inf_json(sum(counts.get(n, 0) for n in members))}
        members = sorted(set(pools["target"]["nodes"]) | set(pools["collision"]["nodes"]),
                         key=list(self.nodes).index)
        pools["any"] = {"nodes": members, "max": _inf_json(sum(counts.get(n, 0) for n in members))}
        for n in pools["any"]["nodes"]:
            if n not in pools and n in counts:
                pools[n] = {"nodes": [n], "max": _inf_json(counts.get(n, 0))}
        return pools

    def _domain(self):
        if self.d.domain is None:
            return {"min": [-1.0, 0.0, -1.0], "max": [1.0, 2.0, 1.0]}
        dd, prefix = self.d.domain
        scope = Scope(consts=self.const_scope(prefix), allow_random=False, where="domain")
        lo, hi = resolve(dd.lo, scope, self.sink), resolve(dd.hi, scope, self.sink)
        if lo is None or hi is None:
            return {"min": [-1.0, 0.0, -1.0], "max": [1.0, 2.0, 1.0]}
        if lo["t"] != "vec3" or hi["t"] != "vec3" or lo["k"] != "num" or hi["k"] != "num":
            self.sink.add(TpaTypeError("a domain is 'domain [x0, y0, z0] .. [x1, y1, z1]' with constant vectors",
                                       dd.span))
            return {"min": [-1.0, 0.0, -1.0], "max": [1.0, 2.0, 1.0]}
        if not all(math.isfinite(x) for x in lo["v"] + hi["v"]):
            self.sink.add(TpaTypeError("the domain must be finite", dd.span))
            return {"min": [-1.0, 0.0, -1.0], "max": [1.0, 2.0, 1.0]}
        if any(a >= b for a, b in zip(lo["v"], hi["v"])):
            self.sink.add(TpaUnsatisfiableError("the domain is empty: each lower bound must be below its upper "
                                                "bound", dd.span))
        return {"min": lo["v"], "max": hi["v"]}

    # ---- lexicon -----------------------------------------------------------------------------------
    def _lexicon(self, dynamics):
        out = {"features": [], "verbs": {}, "relations": {}, "meshes": {}, "silent": []}
        relation_names = {"none"} | {r["name"] for dm in dynamics.values() for r in dm["relations"]}
        for entry, prefix in self.d.lexicon:
            if isinstance(entry, ast.LexFeature):
                hit = self._lex_feature(entry.path, prefix)
                if hit is None:
                    continue
                node, f = hit
                names = _label_names(f)
                words = {}
                for label, ws, span in entry.words:
                    if label not in names:
                        self.sink.add(TpaNameError(f"'{label}' is not a label of feature '{f.key}'", span,
                                                   hint=did_you_mean(label, names)))
                    words[label] = list(ws)
                same = [e for e in out["features"]
                        if (e["node"], e["feature"], e["kind"]) == (node, f.key, entry.kind)]
                if same:  # a later lexicon block adds words to the same entry
                    for label, ws in words.items():
                        have = same[0]["words"].setdefault(label, [])
                        have += [w for w in ws if w not in have]
                else:
                    out["features"].append({"node": node, "feature": f.key, "kind": entry.kind, "words": words})
            elif isinstance(entry, ast.LexVerb):
                key = lookup(self.d.dynamics, str(entry.model), prefix)
                if key is None:
                    self.sink.add(TpaNameError(f"verb for unknown dynamic model '{entry.model}'", entry.model.span,
                                               hint=did_you_mean(str(entry.model), self.d.dynamics)))
                    continue
                out["verbs"].setdefault(key, [])
                out["verbs"][key] += [w for w in entry.words if w not in out["verbs"][key]]
            elif isinstance(entry, ast.LexRelation):
                if entry.relation not in relation_names:
                    self.sink.add(TpaNameError(f"no dynamic model has a relation '{entry.relation}'", entry.span,
                                               hint=did_you_mean(entry.relation, relation_names)))
                out["relations"].setdefault(entry.relation, [])
                out["relations"][entry.relation] += [w for w in entry.words if w not in out["relations"][entry.relation]]
            elif isinstance(entry, ast.LexMesh):
                out["meshes"].setdefault(entry.mesh, [])
                out["meshes"][entry.mesh] += [w for w in entry.words if w not in out["meshes"][entry.mesh]]
            elif isinstance(entry, ast.LexSilent):
                for p in entry.paths:
                    hit = self._lex_feature(p, prefix)
                    if hit:
                        out["silent"].append({"node": hit[0], "feature": hit[1].key})
        return out

    def _lex_feature(self, path: ast.Path, prefix):
        parts = list(path.parts)
        node, rest = self._node_of_path(parts, prefix)
        if node is None:
            self.sink.add(self._bad_feature_path("lexicon", path, prefix))
            return None
        f = self._find_path(self.nodes[node], ast.Path(span=path.span, parts=tuple(rest)))
        return (node, f) if f else None

    def _bad_feature_path(self, where: str, path: ast.Path, prefix: str) -> TpaNameError:
        if lookup(self.nodes, str(path), prefix) is not None:
            return TpaNameError(f"{where}: '{path}' is a node; name one of its features", path.span,
                                hint=f"write '{path}.ATTRIBUTE.FEATURE'")
        return TpaNameError(f"{where}: unknown node in '{path}'", path.span,
                            hint=did_you_mean(path.parts[0], self.nodes))

    def _node_of_path(self, parts, prefix):
        """``Node.Attr.feature`` or ``ns.Node.feature`` -> (node key, feature parts); longest node name first."""
        for n in range(len(parts) - 1, 0, -1):
            key = lookup(self.nodes, ".".join(parts[:n]), prefix)
            if key is not None:
                return key, parts[n:]
        return None, []

    # ---- simulator families ------------------------------------------------------------------------
    def _simulators(self):
        out = []
        objects = [n for n, i in self.nodes.items() if i.tags & {"target", "collision"} and "abstract" not in i.tags]
        for rule, prefix in self.d.sim_rules:
            if rule.quant is None:
                out.append({"family": rule.family, "when": None, "span": str(rule.span)})
                continue
            keys, labels = {}, set()
            for n in objects:
                try:
                    hit = self.nodes[n].find(list(rule.path.parts))
                except _Ambiguous:
                    hit = None
                if hit and hit[2] == len(rule.path.parts):
                    keys[n] = hit[0]
                    labels |= set(_label_names(self.nodes[n].feature(hit[0])))
            if not keys:
                self.sink.add(TpaNameError(f"no object node has a feature '{rule.path}'", rule.path.span))
                continue
            for lab in rule.labels:
                if lab not in labels:
                    self.sink.add(TpaNameError(f"'{lab}' is not a label of '{rule.path}'", rule.span,
                                               hint=did_you_mean(lab, labels)))
            out.append({"family": rule.family, "when": {"quant": rule.quant, "features": keys,
                                                         "labels": list(rule.labels)}, "span": str(rule.span)})
        return out


class _ConstScope(dict):
    """A mapping of constant names that resolves constants lazily, in dependency order."""

    def __init__(self, comp, prefix, pending, state, visit):
        super().__init__()
        self.comp, self.prefix, self.pending, self.visit = comp, prefix, pending, visit

    def _key(self, name):
        return lookup(self.pending, name, self.prefix)

    def __contains__(self, name):
        return self._key(name) is not None

    def __getitem__(self, name):
        key = self._key(name)
        self.visit(key)
        return self.comp.consts[key]

    def __iter__(self):
        return iter(self.pending)

    def keys(self):
        return self.pending.keys()


def _label_names(f: FeatDef) -> list[str]:
    names = [lab.name for lab in f.labels]
    for c in f.cases:
        names += [lab.name for lab in c.labels if lab.name not in names]
    return names


def _flat(v) -> list:
    return list(v) if isinstance(v, list) else [v]


def _reach(s, symbols):
    seen, todo = set(), [s]
    while todo:
        x = todo.pop()
        if x in seen or x not in symbols:
            continue
        seen.add(x)
        todo += [c["symbol"] for c in symbols[x]["children"]]
    return seen


def _inf_json(x):
    return None if x == math.inf else int(x)
