"""The parse-tree -> AST rules of the constructs that keep scenes true to their labels (issue 11):
``otherwise``, role filters, per-model relation words, tables and ``bystanders``; mixed into
:class:`tpadsl.transformer.ToAst`."""

from __future__ import annotations

from lark import Token, Transformer, v_args

from . import ast


@v_args(meta=True)
class TruthRules(Transformer):
    """Transformer methods (``self._span``, ``self._tspan``, ``self._string``, ``self._int`` come from
    the transformer they are mixed into)."""

    def otherwise_decl(self, meta, c):
        kind = str(c[0])
        n = self._int(c[1]) if len(c) > 1 else 0
        return ast.Otherwise(span=self._span(meta), kind=kind, n=n, of=tuple(str(t) for t in c[2:]))

    def role_filter(self, meta, c):
        negate = isinstance(c[1], Token) and c[1].type == "NOT"
        names = [t for t in c[1:] if isinstance(t, Token) and t.type == "NAME"]
        return ast.RoleFilter(span=self._span(meta), path=c[0], negate=negate, labels=tuple(str(t) for t in names),
                              label_spans=tuple(self._tspan(t) for t in names))

    def relation_words(self, meta, c):
        return ast.RelationWords(span=self._span(meta), relation=str(c[0]), words=c[1])

    def let_decl(self, meta, c):
        return ast.Let(span=self._span(meta), name=str(c[0]), expr=c[1])

    def operand(self, meta, c):
        if isinstance(c[0], Token) and c[0].type == "FIXED":
            return ast.Operand(span=self._span(meta), fixed=True, expr=c[1])
        return ast.Operand(span=self._span(meta), fixed=False, expr=c[0])

    def kwarg(self, meta, c):
        return ("kwarg", str(c[0]), c[1], self._tspan(c[0]))

    def constraint(self, meta, c):
        ops = tuple(x for x in c[1:] if isinstance(x, ast.Operand))
        kwargs = tuple(x[1:] for x in c[1:] if isinstance(x, tuple))
        return ast.Constraint(span=self._span(meta), kind=str(c[0]), kind_span=self._tspan(c[0]),
                              operands=ops, kwargs=kwargs)

    def _block(self, meta, kind, c):
        name = str(c[0])
        rest = c[1:]
        weight = None
        if rest and isinstance(rest[0], tuple) and rest[0][0] == "weight":
            weight, rest = rest[0][1], rest[1:]
        return ast.Block(span=self._span(meta), kind=kind, name=name, weight=weight, conds=(), items=tuple(rest))

    def variant_block(self, meta, c):
        return self._block(meta, "variant", c)

    def relation_block(self, meta, c):
        return self._block(meta, "relation", c)

    def cond(self, meta, c):
        return ast.Cond(span=self._span(meta), key=str(c[0]), negate=str(c[1]) == "!=", value=str(c[2]))

    def when_dyn(self, meta, c):
        conds = tuple(x for x in c if isinstance(x, ast.Cond))
        items = tuple(x for x in c if not isinstance(x, ast.Cond))
        return ast.Block(span=self._span(meta), kind="when", name=None, weight=None, conds=conds, items=items)

    def table_entry(self, meta, c):
        return (self._string(c[0]), c[1], self._tspan(c[0]))

    def table_decl(self, meta, c):
        return ast.Table(span=self._span(meta), name=c[0], type=str(c[1]), type_span=self._tspan(c[1]),
                         entries=tuple(c[2:]))

    def extend_table(self, meta, c):
        return ast.Table(span=self._span(meta), name=c[0], type="", type_span=self._span(meta),
                         entries=tuple(c[1:]), mode="extend")

    def bys_silent(self, meta, c):
        return ("silent", tuple(c))

    def bystanders_decl(self, meta, c):
        silent = tuple(p for x in c if isinstance(x, tuple) for p in x[1])
        items = tuple(x for x in c if not isinstance(x, tuple))
        return ast.Bystanders(span=self._span(meta), free=False, items=items, silent=silent)

    def bystanders_free(self, meta, c):
        return ast.Bystanders(span=self._span(meta), free=True)
