"""The typed scene: frozen dataclasses for everything a scene file holds (re-exported by
:mod:`tpadsl.scene`, which loads and validates them; read that module's docstring first).

Values keep their JSON form except that arrays become tuples: a feature value is a number, a
string, or a 3-tuple whose entries may be the strings ``"inf"`` / ``"-inf"`` (unbounded
constants). Mappings are read-only views.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Iterator, Mapping

Vec3 = tuple[float, float, float]
Value = Any   # float | int | str | tuple


def freeze(v: Any) -> Any:
    """JSON value -> its frozen form (lists -> tuples, dicts -> read-only mappings)."""
    if isinstance(v, list):
        return tuple(freeze(x) for x in v)
    if isinstance(v, dict):
        return MappingProxyType({k: freeze(x) for k, x in v.items()})
    return v


def thaw(v: Any) -> Any:
    """The inverse of :func:`freeze`: what ``json.dumps`` writes back byte for byte."""
    if isinstance(v, tuple):
        return [thaw(x) for x in v]
    if isinstance(v, Mapping):
        return {k: thaw(x) for k, x in v.items()}
    return v


def _ro(d: Mapping | None) -> Mapping:
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True, slots=True, kw_only=True)
class Domain:
    """The axis-aligned box a scene lives in, ``min`` and ``max`` corners [m], y up."""

    min: Vec3
    max: Vec3

    @property
    def size(self) -> Vec3:
        return tuple(b - a for a, b in zip(self.min, self.max))

    def to_json(self) -> dict:
        return {"min": list(self.min), "max": list(self.max)}


# The domain of a grammar that declares none (the compiler writes it into the IR; every scene
# file then carries its domain). The one place this default is written.
DEFAULT_DOMAIN = Domain(min=(-1.0, 0.0, -1.0), max=(1.0, 2.0, 1.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class Feature:
    """One feature of a node: the label drawn and the value drawn within it."""

    label: str
    value: Value


@dataclass(frozen=True, slots=True, kw_only=True)
class Node:
    """A node of the scene's parse tree: ``attributes`` maps attribute -> feature -> Feature
    (only nodes with features have attributes)."""

    id: str
    symbol: str
    attributes: Mapping[str, Mapping[str, Feature]] | None
    children: tuple[Node, ...] = ()

    def feature(self, key: str) -> Feature | None:
        """The feature ``"Attribute.feature"`` (e.g. ``"Shape.shape"``), or None."""
        attr, _, name = key.partition(".")
        return ((self.attributes or {}).get(attr) or {}).get(name)

    def value(self, key: str, default: Any = None) -> Any:
        f = self.feature(key)
        return default if f is None else f.value

    def label(self, key: str) -> str | None:
        f = self.feature(key)
        return None if f is None else f.label

    def features(self) -> Iterator[tuple[str, Feature]]:
        """Every ("Attribute.feature", Feature) of this node, in file order."""
        for attr, feats in (self.attributes or {}).items():
            for name, f in feats.items():
                yield f"{attr}.{name}", f

    def walk(self) -> Iterator[Node]:
        """This node and every node below it, depth first."""
        yield self
        for c in self.children:
            yield from c.walk()


@dataclass(frozen=True, slots=True, kw_only=True)
class SceneObject:
    """A physical object: ``binds`` are the named values the grammar binds (``position``,
    ``size`` [m], ``material``, ...), ``bind_labels`` their labels; ``velocity`` [m/s] when the
    grammar binds ``velocity_value`` and ``velocity_direction``; ``node`` its tree node."""

    id: str
    symbol: str
    pool: str | None          # "target" | "collision" | None
    static: bool
    binds: Mapping[str, Value]
    bind_labels: Mapping[str, str]
    node: Node
    velocity: Vec3 | None = None

    @property
    def position(self) -> Vec3:
        """Centre [m]."""
        return self.binds["position"]

    @property
    def size(self) -> Vec3:
        """Full extent along x, y, z [m]."""
        return self.binds["size"]

    @property
    def material(self) -> str | None:
        return self.binds.get("material")

    @property
    def shape(self) -> str | None:
        """The shape id (``Shape.shape``, else a ``shape`` bind)."""
        return self.node.value("Shape.shape", self.binds.get("shape"))

    def feature(self, key: str) -> Feature | None:
        return self.node.feature(key)

    def value(self, key: str, default: Any = None) -> Any:
        return self.node.value(key, default)


@dataclass(frozen=True, slots=True, kw_only=True)
class Environment:
    """The node tagged ``[environment]`` with the settings simulators read, defaults applied:
    ``Boundary.boundary`` ("floor"), ``Boundary.condition`` ("slip"), ``Boundary.friction`` (0),
    ``ExternalForce.force_value`` (0, -9.81, 0) [m/s²], ``Temporal.fps`` (24) [1/s],
    ``Temporal.total_frames`` (48)."""

    node: Node | None
    boundary: str = "floor"
    condition: str = "slip"
    friction: float = 0.0
    gravity: Vec3 = (0.0, -9.81, 0.0)
    fps: float = 24.0
    total_frames: int = 48

    @property
    def duration(self) -> float:
        """Simulated time [s]: total_frames / fps."""
        return self.total_frames / self.fps


@dataclass(frozen=True, slots=True, kw_only=True)
class RenderSettings:
    """The node tagged ``[render]`` and what its ``Output`` attribute asks for (None: the
    renderer's default): ``views``, ``resolution`` [px, square], ``samples``, ``engine``."""

    node: Node | None
    views: int | None = None
    resolution: int | None = None
    samples: int | None = None
    engine: str | None = None

    def output(self) -> dict:
        """The Output settings present, as a dict."""
        return {k: v for k in ("views", "resolution", "samples", "engine")
                if (v := getattr(self, k)) is not None}


@dataclass(frozen=True, slots=True, kw_only=True)
class OperandRef:
    """The object feature a constraint operand reads (``component``: 0-2 for x, y, z)."""

    role: str
    object: str
    feature: str
    component: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Operand:
    text: str
    fixed: bool               # a criteria operand, kept while the sampler resampled
    value: Value
    ref: OperandRef | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Constraint:
    """One constraint of the dynamic model with its operands' final values."""

    kind: str
    span: str                 # file:line:col in the grammar
    params: Mapping[str, float]
    operands: tuple[Operand, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class DynamicModel:
    """The dynamic model drawn: its name, variants, relation, roles (role -> object id)."""

    model: str
    variants: tuple[str, ...]
    relation: str
    roles: Mapping[str, str]
    constraints: tuple[Constraint, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Relabel:
    """A value the sampler moved out of its label, and the label it was given instead."""

    object: str
    feature: str
    before: str
    after: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Provenance:
    """Where a scene comes from: enough to replay it (same IR, seed and index)."""

    format_version: int
    tool_version: str
    ir_hash: str
    ir_source: str | None
    grammar: str | None
    grammar_version: str | None
    seed: int
    index: int
    attempts: int


def finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
