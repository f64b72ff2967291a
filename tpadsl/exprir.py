"""Queries on expression IR (see :mod:`tpadsl.exprs` for its form): no AST, no closures."""

from __future__ import annotations

from .functions import REGISTRY


def walk(e: dict):
    """Every node of an expression tree, depth first."""
    yield e
    for c in ("a", "b"):
        if c in e:
            yield from walk(e[c])
    for x in e.get("items", ()) or ():
        yield from walk(x)
    for x in e.get("args", ()) or ():
        yield from walk(x)


def is_random(e: dict) -> bool:
    return any((n["k"] == "call" and REGISTRY[n["f"]].random) or (n["k"] == "op" and n["op"] == "+-")
               for n in walk(e))
