"""Random draws for the sampler: a block-buffered U[0,1) source and weighted picks."""

from __future__ import annotations


import numpy as np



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


def _with(vec, i, x):
    v = list(vec)
    v[i] = x
    return tuple(v)
