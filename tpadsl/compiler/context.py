"""The state every compiler pass shares: the merged definitions, the error sink and the symbol
table of constants and flattened nodes, with the name look-ups the passes have in common."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .. import ast
from ..errors import ErrorSink, TpaNameError, did_you_mean
from ..loader import Definitions, lookup
from ..span import Span

FEATURE_TYPES = {"real": "real", "int": "real", "vec3": "vec3", "dir": "vec3", "symbol": "str"}


@dataclass(slots=True)
class FeatDef:
    """A feature of one node during compilation: its declaration and its labels or cases."""

    key: str
    attr: str
    decl: ast.Feature
    labels: list  # ast.Label, for non-dependent features
    cases: list  # ast.Case, for dependent features
    prefix: str


@dataclass(slots=True)
class NodeInfo:
    """A node after inheritance: tags, attributes (with their features) and binds."""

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
            raise Ambiguous([h.key for h in hits])
        return None

    def names(self):
        out = list(self.binds)
        for f in self.features():
            out += [f.decl.name, f.key]
        return out


class Ambiguous(Exception):
    """A feature name that several attributes of one node declare."""

    def __init__(self, keys):
        self.keys = keys



class Context:
    """The symbol table the passes fill in order: constants, then nodes, then the rest."""

    def __init__(self, defs: Definitions, sink: ErrorSink):
        self.d = defs
        self.sink = sink
        self.consts: dict[str, dict] = {}
        self.nodes: dict[str, NodeInfo] = {}
        self.flattening: list[str] = []
        # False once a symbol of the productions is unknown: reachability and object counts are
        # then unreliable, and the checks built on them would only repeat that error.
        self.symbols_complete = True

    def const_scope(self, prefix: str) -> dict:
        """Constants visible from a definition in namespace ``prefix`` (short names first)."""
        if not prefix:
            return self.consts
        out = dict(self.consts)
        for k, v in self.consts.items():
            if k.startswith(prefix):
                out[k[len(prefix):]] = v
        return out

    def find_path(self, info: NodeInfo, p: ast.Path) -> FeatDef | None:
        try:
            hit = info.find(list(p.parts))
        except Ambiguous as a:
            self.sink.add(TpaNameError(f"'{p}' is ambiguous in node {info.name}: {', '.join(a.keys)}", p.span))
            return None
        if hit is None or hit[2] != len(p.parts):
            self.sink.add(TpaNameError(f"node {info.name} has no feature '{p}'", p.span,
                                       hint=did_you_mean(str(p), info.names())))
            return None
        return info.feature(hit[0])

    def node_of_path(self, parts, prefix):
        """``Node.Attr.feature`` or ``ns.Node.feature`` -> (node key, feature parts); longest node name first."""
        for n in range(len(parts) - 1, 0, -1):
            key = lookup(self.nodes, ".".join(parts[:n]), prefix)
            if key is not None:
                return key, parts[n:]
        return None, []

    def bad_feature_path(self, where: str, path: ast.Path, prefix: str) -> TpaNameError:
        if lookup(self.nodes, str(path), prefix) is not None:
            return TpaNameError(f"{where}: '{path}' is a node; name one of its features", path.span,
                                hint=f"write '{path}.ATTRIBUTE.FEATURE'")
        return TpaNameError(f"{where}: unknown node in '{path}'", path.span,
                            hint=did_you_mean(path.parts[0], self.nodes))

    def word_span(self, span, word: str):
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

    def local(self, info: NodeInfo, parts, f: FeatDef):
        try:
            return info.find(parts)
        except Ambiguous as a:
            raise TpaNameError(f"'{parts[0]}' is ambiguous in node {info.name}: {', '.join(a.keys)}", f.decl.span)


def label_names(f: FeatDef) -> list[str]:
    """The labels of a feature, those of its ``when`` blocks included, in order of appearance."""
    names = [lab.name for lab in f.labels]
    for c in f.cases:
        names += [lab.name for lab in c.labels if lab.name not in names]
    return names

