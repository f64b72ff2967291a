"""Loading .tpa files: imports, namespaces, and merging of define / extend / override.

The result is a :class:`Definitions` table that the compiler's semantic passes read.
``import "x.tpa"`` merges x's definitions into the importer's namespace; ``import "x.tpa" as ns``
puts them under ``ns.`` (names inside x still resolve to x's own definitions first).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from . import ast
from .errors import ErrorSink, TpaCycleError, TpaImportError, TpaNameError, did_you_mean
from .parser import parse


@dataclass(slots=True)
class Def:
    """One named definition with the namespace it was written in."""

    node: object
    prefix: str  # "" or "ns."
    extends: list = field(default_factory=list)  # later `extend` blocks, in order


@dataclass(slots=True)
class Definitions:
    consts: dict = field(default_factory=dict)
    productions: dict = field(default_factory=dict)
    nodes: dict = field(default_factory=dict)
    dynamics: dict = field(default_factory=dict)
    feature_exts: list = field(default_factory=list)  # (ast.ExtendFeature, prefix)
    lexicon: list = field(default_factory=list)  # (entry, prefix)
    sim_rules: list = field(default_factory=list)  # (rule, prefix) in priority order
    start: tuple | None = None  # (ast.Start, prefix)
    domain: tuple | None = None
    grammar: ast.GrammarDecl | None = None
    sources: dict = field(default_factory=dict)  # file -> text
    files: list = field(default_factory=list)


def default_search_path() -> list[Path]:
    """Directories searched for imports after the importing file's own directory."""
    paths = [Path(p) for p in os.environ.get("TPADSL_PATH", "").split(os.pathsep) if p]
    paths.append(Path(str(resources.files("tpadsl.grammar"))))
    return paths


class Loader:
    def __init__(self, *, search_path=None, sink: ErrorSink):
        self.search_path = [Path(p) for p in (search_path or [])] + default_search_path()
        self.sink = sink
        self.defs = Definitions()
        self._loading: list[Path] = []
        self._loaded: set[tuple[Path, str]] = set()
        self._singletons: dict[str, tuple] = {}  # what -> (import depth, file, span)
        self._depth = 0  # 1 while in the top file, 2 in a file it imports, ...

    # -- files -----------------------------------------------------------------------------------
    def load_file(self, path, *, display: str | None = None) -> None:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise TpaImportError(f"cannot read {path}: {exc.strerror if isinstance(exc, OSError) else exc}")
        self.load_text(text, filename=display or str(path), real_path=p.resolve())

    def load_text(self, text: str, *, filename: str, real_path: Path | None = None, prefix: str = "") -> None:
        self.defs.sources[filename] = text  # before parsing: a syntax error quotes it too
        module = parse(text, filename=filename)
        if filename not in self.defs.files:
            self.defs.files.append(filename)
        if real_path is not None:
            self._loading.append(real_path)
        self._depth += 1
        try:
            self._module(module, prefix, real_path.parent if real_path else Path.cwd())
        finally:
            self._depth -= 1
            if real_path is not None:
                self._loading.pop()

    def _resolve_import(self, imp: ast.Import, base_dir: Path) -> Path:
        cands = [base_dir / imp.path] + [d / imp.path for d in self.search_path]
        for c in cands:
            if c.is_file():
                return c.resolve()
        raise TpaImportError(f"cannot find imported file '{imp.path}'", imp.span,
                             hint="searched " + ", ".join(str(c.parent) for c in cands[:4]))

    def _import(self, imp: ast.Import, prefix: str, base_dir: Path) -> None:
        try:
            target = self._resolve_import(imp, base_dir)
        except TpaImportError as e:
            self.sink.add(e)
            return
        if target in self._loading:
            chain = " -> ".join(p.name for p in self._loading[self._loading.index(target):] + [target])
            self.sink.add(TpaCycleError(f"import cycle: {chain}", imp.span))
            return
        sub = prefix + (imp.alias + "." if imp.alias else "")
        if (target, sub) in self._loaded:
            return
        self._loaded.add((target, sub))
        try:
            text = target.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            self.sink.add(TpaImportError(f"cannot read imported file '{imp.path}': {exc}", imp.span))
            return
        display = os.path.relpath(target) if not os.path.relpath(target).startswith("..") else str(target)
        self.load_text(text, filename=display, real_path=target, prefix=sub)

    # -- definitions -----------------------------------------------------------------------------
    def _module(self, module: ast.Module, prefix: str, base_dir: Path) -> None:
        d = self.defs
        for item in module.items:
            if isinstance(item, ast.Import):
                self._import(item, prefix, base_dir)
            elif isinstance(item, ast.GrammarDecl):
                if self._singleton("grammar", item, module):
                    d.grammar = item
            elif isinstance(item, ast.Const):
                self._define(d.consts, prefix + item.name, item, prefix, item.override, "constant")
            elif isinstance(item, ast.Start):
                if self._singleton("start", item, module):
                    d.start = (item, prefix)
            elif isinstance(item, ast.Domain):
                if self._singleton("domain", item, module):
                    d.domain = (item, prefix)
            elif isinstance(item, ast.Production):
                self._define(d.productions, prefix + str(item.lhs), item, prefix, item.override, "production")
            elif isinstance(item, ast.NodeDecl):
                self._node_or_dynamic(d.nodes, item, prefix, "node")
            elif isinstance(item, ast.Dynamic):
                self._node_or_dynamic(d.dynamics, item, prefix, "dynamic model")
            elif isinstance(item, ast.ExtendFeature):
                d.feature_exts.append((item, prefix))
            elif isinstance(item, ast.Lexicon):
                d.lexicon.extend((e, prefix) for e in item.entries)
            elif isinstance(item, ast.Simulators):
                rules = [(r, prefix) for r in item.rules]
                d.sim_rules = rules + d.sim_rules if item.extend else d.sim_rules + rules

    def _singleton(self, what: str, item, module: ast.Module) -> bool:
        """Whether this ``grammar`` / ``start`` / ``domain`` declaration is the one in force.

        One per file; the importing file's declaration wins over an imported one, whatever the
        order of the statements; between two imported files the first one loaded wins.
        """
        depth = self._depth
        prev = self._singletons.get(what)
        if prev is not None and prev[1] == module.file:
            self.sink.add(TpaNameError(f"a second '{what}' declaration (the first is at {prev[2]})", item.span))
            return False
        if prev is not None and prev[0] <= depth:
            return False
        self._singletons[what] = (depth, module.file, item.span)
        return True

    def _lookup_key(self, table: dict, name: str, prefix: str) -> str | None:
        if prefix and prefix + name in table:
            return prefix + name
        return name if name in table else None

    def _define(self, table, key, node, prefix, override, what):
        if override:
            existing = self._lookup_key(table, key[len(prefix):], prefix)
            if existing is None:
                self.sink.add(TpaNameError(f"override of unknown {what} '{key[len(prefix):]}'", _name_span(node),
                                           hint=did_you_mean(key[len(prefix):], table)))
                return
            table[existing] = Def(node, prefix)
            return
        if key in table:
            prev = _name_span(table[key].node)
            hint = "write 'override' to replace it" + (" or 'extend' to add to it" if what in ("node", "dynamic model")
                                                        else "")
            self.sink.add(TpaNameError(f"{what} '{key}' is already defined (at {prev})", _name_span(node), hint=hint))
            return
        table[key] = Def(node, prefix)

    def _node_or_dynamic(self, table, item, prefix, what):
        name = str(item.name)
        if item.mode == "extend":
            key = self._lookup_key(table, name, prefix)
            if key is None:
                self.sink.add(TpaNameError(f"extend of unknown {what} '{name}'", item.name.span,
                                           hint=did_you_mean(name, table)))
                return
            table[key].extends.append((item, prefix))
            return
        self._define(table, prefix + name, item, prefix, item.mode == "override", what)


def _name_span(node):
    """Where a definition's name is written (the whole definition for a constant)."""
    if isinstance(node, ast.Production):
        return node.lhs.span
    if isinstance(node, (ast.NodeDecl, ast.Dynamic)):
        return node.name.span
    return node.span


def lookup(table: dict, name: str, prefix: str) -> str | None:
    """The key of ``name`` seen from a definition written in namespace ``prefix``."""
    if prefix and prefix + name in table:
        return prefix + name
    return name if name in table else None
