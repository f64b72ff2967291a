"""Weighted choices from U[0,1) draws: cumulative weights once, then one draw per choice."""

from __future__ import annotations


def pick(cum, total, u) -> int:
    """The index chosen by ``u`` in [0, 1) among weights whose running sums are ``cum``."""
    x = u * total
    for i, c in enumerate(cum):
        if x < c:
            return i
    return len(cum) - 1


def cumulate(weights):
    """(running sums, total) of ``weights``."""
    cum, s = [], 0.0
    for w in weights:
        s += w
        cum.append(s)
    return cum, s
