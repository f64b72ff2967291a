"""Simulator and renderer backends: the interface, entry-point discovery and lazy loading.

A backend is a separate distribution that declares an entry point in group
``tpadsl.backends`` naming a :class:`Simulator` or :class:`Renderer` subclass::

    [project.entry-points."tpadsl.backends"]
    warp-ipc = "tpadsl_warp_ipc:SimulatorWarpIpc"

:func:`available_backends` lists them from installed metadata without importing anything;
:func:`load_backend` imports one by name. Importing this module never imports warp or bpy.
See docs/backends.md.
"""

from __future__ import annotations

import abc
import enum
import importlib.util
import inspect
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar, Iterable, Iterator, Mapping, Sequence

# The backend errors live with the others in tpadsl.errors; backends import them from here.
from .errors import (BackendError, BackendNotFoundError, BackendUnavailableError, SimulationFailed,  # noqa: F401
                     TpaError, did_you_mean)

if TYPE_CHECKING:
    from .scene import Scene
    from .simresult import SimResult, SimResultWriter

ENTRY_POINT_GROUP = "tpadsl.backends"


# ---- interface ----------------------------------------------------------------------------


class BackendKind(str, enum.Enum):
    SIMULATOR = "simulator"
    RENDERER = "renderer"


def device_type(device: str) -> str:
    """``"cpu"`` or ``"cuda"`` for a device string ``cpu``, ``cuda`` or ``cuda:N``."""
    kind, _, ordinal = device.partition(":")
    if kind not in ("cpu", "cuda") or (ordinal and (kind == "cpu" or not ordinal.isdigit())):
        raise BackendError(f"invalid device {device!r}: expected 'cpu', 'cuda' or 'cuda:N'")
    return kind


FEATURE_SITES = ("object", "target", "collision", "environment", "render")


@dataclass(frozen=True, slots=True, kw_only=True)
class FeatureUse:
    """A feature a backend reads from scenes (declared in :attr:`Backend.features`).

    ``on``: which nodes carry it, one of :data:`FEATURE_SITES` ("object" is every object,
    "target"/"collision" one pool, "environment"/"render" the node of that tag); ``keys``:
    ``"Attribute.feature"`` names or ``"bind:NAME"`` for a bind, any one of which serves;
    ``needed``: a scene without it cannot run (else the backend uses a default).
    """

    on: str
    keys: tuple[str, ...]
    needed: bool = False
    why: str = ""

    def __post_init__(self):
        if self.on not in FEATURE_SITES or not self.keys:
            raise ValueError(f"FeatureUse(on={self.on!r}, keys={self.keys!r}): on is one of {FEATURE_SITES}")


class Backend(abc.ABC):
    """Base of every backend. Subclasses set the class attributes and do no work at import.

    ``capabilities`` names what the backend can do (``"ipc"``, ``"mpm"``, ``"cpu"``,
    ``"cuda"``, ``"rgb"``, ``"depth"``, ...); ``requires`` lists import names checked before
    instantiation, with ``install_names`` mapping an import name to what to ``pip install``;
    ``features`` declares the scene features it reads (:class:`FeatureUse`), so that
    ``tpadsl check --backend NAME`` can tell a grammar that lacks one.
    Options given to :func:`load_backend` are the constructor's keyword arguments.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[BackendKind]
    version: ClassVar[str] = "0+unknown"
    capabilities: ClassVar[frozenset[str]] = frozenset()
    requires: ClassVar[tuple[str, ...]] = ()
    install_names: ClassVar[Mapping[str, str]] = MappingProxyType({})
    features: ClassVar[tuple[FeatureUse, ...]] = ()

    def prepare(self, *, cache_dir: Path, device: str) -> None:
        """Do expensive one-time setup (import heavy modules, compile kernels, load assets)."""

    def close(self) -> None:
        """Release devices, processes and files; safe to call twice."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def check_device(self, device: str) -> None:
        """Raise :class:`BackendUnavailableError` unless ``device`` is in the capabilities."""
        kind = device_type(device)
        if kind not in self.capabilities:
            have = ", ".join(sorted(c for c in self.capabilities if c in ("cpu", "cuda")))
            raise BackendUnavailableError(
                f"backend {self.name!r} cannot run on {device!r} (devices: {have or 'none'})")


class Simulator(Backend):
    """A physics simulator of one ``family`` (``"ipc"``, ``"mpm"``, ...)."""

    kind = BackendKind.SIMULATOR
    family: ClassVar[str] = ""

    @abc.abstractmethod
    def run(self, scene: Scene, *, out_dir: Path, device: str) -> SimResult:
        """Simulate a scene (a :class:`~tpadsl.scene.Scene`; during the move from dicts a scene
        dict may also come: :func:`tpadsl.scene.as_scene` / :func:`~tpadsl.scene.scene_dict`).

        Writes the result to ``result_dir(out_dir)`` (``<out_dir>/sim``) and returns it
        opened. Raises :class:`SimulationFailed` when the simulation diverges.
        """

    def open_result(self, scene: Scene | Mapping[str, Any], *, out_dir: Path, device: str, fps: float,
                    parameters: Mapping[str, Any] | None = None,
                    overwrite: bool = False) -> SimResultWriter:
        """A :class:`~tpadsl.simresult.SimResultWriter` for ``<out_dir>/sim`` with provenance
        filled in from this backend, the device and the scene's hash; ``fps`` in [1/s]."""
        from .simresult import Provenance, SimResultWriter, hash_scene, result_dir

        prov = Provenance(simulator=self.name, simulator_version=self.version, device=device,
                          scene_sha256=hash_scene(scene))
        return SimResultWriter(result_dir(out_dir), fps=fps, provenance=prov,
                               parameters=parameters, overwrite=overwrite)


@dataclass(frozen=True, slots=True, kw_only=True)
class RenderResult:
    """Files a renderer produced, relative to ``out_dir``, for ``views`` x ``n_frames`` images."""

    out_dir: Path
    files: tuple[Path, ...]
    views: int
    n_frames: int
    passes: tuple[str, ...] = ("rgb",)


@dataclass(frozen=True, slots=True, kw_only=True)
class RenderJob:
    """One scene to render: the scene dict, its simulation result, where the images go,
    ``views`` cameras and ``resolution`` (width, height) px; ``name`` names it in messages."""

    name: str
    scene: Scene
    sim: SimResult
    out_dir: Path
    views: int
    resolution: tuple[int, int]


class Renderer(Backend):
    """Renders a simulation result into images (passes such as ``"rgb"``, ``"depth"``).

    ``passes`` lists every pass the renderer can write (what :meth:`render_many` renders when
    not told otherwise).
    """

    kind = BackendKind.RENDERER
    passes: ClassVar[tuple[str, ...]] = ("rgb",)

    def fallback_result(self, scene: Scene, scene_dir: Path) -> SimResult:
        """A result to render when ``<scene_dir>/sim`` holds none (written there and returned
        opened). This base renderer has none and raises :class:`BackendError`."""
        raise BackendError(f"no simulation result in {Path(scene_dir) / 'sim'}; run `tpadsl simulate` "
                           f"first (renderer {self.name!r} has no fallback)")

    def render_many(self, jobs: Iterable[RenderJob], *, device: str,
                    passes: Sequence[str] | None = None) -> Iterator[tuple[RenderJob, RenderResult | TpaError]]:
        """Render each job in turn, yielding (job, its :class:`RenderResult` or the
        :class:`~tpadsl.errors.TpaError` that failed it): one failing scene does not stop the
        others. ``passes`` defaults to :attr:`passes`. A backend may override this to batch
        scenes (one process for many)."""
        for job in jobs:
            try:
                res = self.render(job.scene, job.sim, out_dir=job.out_dir, views=job.views, device=device,
                                  passes=tuple(passes or self.passes), resolution=job.resolution)
            except TpaError as exc:
                yield job, exc
                continue
            yield job, res

    @abc.abstractmethod
    def render(self, scene: Scene, sim: SimResult, *, out_dir: Path, views: int,
               device: str, passes: Sequence[str] = ("rgb",),
               resolution: tuple[int, int] = (512, 512)) -> RenderResult:
        """Render ``views`` camera views of every frame of ``scene`` (a
        :class:`~tpadsl.scene.Scene`, or during the move from dicts a scene dict);
        ``resolution`` is (width, height) px."""


# ---- discovery ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class BackendInfo:
    """An installed backend, known from metadata alone (nothing imported)."""

    name: str
    value: str
    distribution: str | None
    version: str | None

    @property
    def module(self) -> str:
        return self.value.partition(":")[0].strip()


def _entry_points() -> list[metadata.EntryPoint]:
    return list(metadata.entry_points(group=ENTRY_POINT_GROUP))


def _info(ep: metadata.EntryPoint) -> BackendInfo:
    dist = getattr(ep, "dist", None)
    return BackendInfo(name=ep.name, value=ep.value,
                       distribution=dist.metadata["Name"] if dist else None,
                       version=dist.version if dist else None)


def available_backends() -> list[BackendInfo]:
    """Installed backends, sorted by name, read from entry-point metadata without imports."""
    seen: dict[tuple[str, str], BackendInfo] = {}
    for ep in _entry_points():
        seen.setdefault((ep.name, ep.value), _info(ep))
    return sorted(seen.values(), key=lambda i: (i.name, i.distribution or ""))


def _entry_point(name: str) -> metadata.EntryPoint:
    eps = _entry_points()
    matches = {ep.value: ep for ep in eps if ep.name == name}
    if len(matches) > 1:
        where = ", ".join(f"{_info(ep).distribution} ({v})" for v, ep in matches.items())
        raise BackendError(f"backend name {name!r} is declared by several distributions: "
                           f"{where}; uninstall one")
    if matches:
        return next(iter(matches.values()))
    names = sorted({ep.name for ep in eps})
    listed = f"installed: {', '.join(names)}" if names else "no backends installed"
    raise BackendNotFoundError(f"unknown backend {name!r}; {listed}",
                               hint=did_you_mean(name, names) or INSTALL_HINT)


INSTALL_HINT = "install one with `pip install ./backends/<name>`; see docs/backends.md"


def _missing_requirements(cls: type[Backend]) -> list[str]:
    missing = []
    for mod in cls.requires:
        try:
            found = importlib.util.find_spec(mod) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(mod)
    return missing


def _unavailable(backend: str, modules: Iterable[str],
                 install_names: Mapping[str, str]) -> BackendUnavailableError:
    modules = list(modules)
    pkgs = " ".join(install_names.get(m, m) for m in modules)
    return BackendUnavailableError(
        f"backend unavailable: install {pkgs} (backend {backend!r} needs module"
        f"{'s' if len(modules) > 1 else ''} {', '.join(repr(m) for m in modules)})")


def load_backend_class(name: str) -> type[Backend]:
    """Import the class of installed backend ``name``, without instantiating it."""
    ep = _entry_point(name)
    try:
        cls = ep.load()
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.partition(".")[0] != ep.value.partition(":")[0].split(".")[0]:
            raise _unavailable(name, [exc.name], {}) from exc
        raise BackendError(f"backend {name!r}: cannot import {ep.value!r}: {exc}") from exc
    except Exception as exc:
        raise BackendError(f"backend {name!r}: importing {ep.value!r} failed: "
                           f"{type(exc).__name__}: {exc}") from exc
    if not (isinstance(cls, type) and issubclass(cls, (Simulator, Renderer))) \
            or inspect.isabstract(cls):
        raise BackendError(f"backend {name!r}: entry point {ep.value!r} is not a concrete "
                           f"tpadsl.backends.Simulator or Renderer subclass")
    return cls


def load_backend(name: str, **options: Any) -> Backend:
    """Import, check and instantiate backend ``name``; ``options`` go to its constructor.

    Raises :class:`BackendNotFoundError` (with "did you mean ...?") for unknown names and
    :class:`BackendUnavailableError` ("backend unavailable: install X") when a module in its
    ``requires`` cannot be found.
    """
    cls = load_backend_class(name)
    missing = _missing_requirements(cls)
    if missing:
        raise _unavailable(name, missing, cls.install_names)
    try:
        inspect.signature(cls).bind(**options)
    except TypeError as exc:
        raise BackendError(f"backend {name!r}: bad options {sorted(options)}: {exc}") from None
    return cls(**options)


def find_simulator(family: str, *, capabilities: Iterable[str] = (), **options: Any) -> Simulator:
    """Load the first installed simulator (by name) of ``family`` with all ``capabilities``.

    Candidates whose requirements are missing are skipped; if every match is, the first
    one's :class:`BackendUnavailableError` is raised. Backends that fail to import are named
    in the :class:`BackendNotFoundError` raised when nothing matches.
    """
    wanted = frozenset(capabilities)
    unavailable: list[BackendUnavailableError] = []
    broken: list[str] = []
    families: set[str] = set()
    for info in available_backends():
        try:
            cls = load_backend_class(info.name)
        except BackendError:
            broken.append(info.name)
            continue
        if not issubclass(cls, Simulator):
            continue
        families.add(cls.family)
        if cls.family != family or not wanted <= cls.capabilities:
            continue
        try:
            sim = load_backend(info.name, **options)
        except BackendUnavailableError as exc:
            unavailable.append(exc)
            continue
        assert isinstance(sim, Simulator)
        return sim
    if unavailable:
        raise unavailable[0]
    need = f" with {', '.join(sorted(wanted))}" if wanted else ""
    have = (f"installed families: {', '.join(sorted(families))}" if families
            else "no simulators installed")
    if broken:
        have += f"; could not import: {', '.join(broken)}"
    raise BackendNotFoundError(f"no simulator of family {family!r}{need}; {have}",
                               hint=did_you_mean(family, families) or INSTALL_HINT)


def find_renderer(name: str | None = None, **options: Any) -> Renderer:
    """Load renderer ``name``, or the first installed renderer (by name) when ``name`` is None."""
    if name is not None:
        r = load_backend(name, **options)
        if not isinstance(r, Renderer):
            raise BackendError(f"backend {name!r} is a {r.kind.value}, not a renderer")
        return r
    unavailable: list[BackendUnavailableError] = []
    for info in available_backends():
        try:
            cls = load_backend_class(info.name)
        except BackendError:
            continue
        if issubclass(cls, Renderer):
            try:
                r = load_backend(info.name, **options)
            except BackendUnavailableError as exc:
                unavailable.append(exc)
                continue
            assert isinstance(r, Renderer)
            return r
    if unavailable:
        raise unavailable[0]
    raise BackendNotFoundError("no renderer installed", hint=INSTALL_HINT)


# ---- the `tpadsl backends` table --------------------------------------------------------


def format_backends_table(infos: Sequence[BackendInfo]) -> str:
    """A plain-text table of backends (name, distribution, version, entry point)."""
    if not infos:
        return "no backends installed"
    rows = [("NAME", "DISTRIBUTION", "VERSION", "ENTRY POINT")]
    rows += [(i.name, i.distribution or "?", i.version or "?", i.value) for i in infos]
    widths = [max(len(r[c]) for r in rows) for c in range(3)]
    return "\n".join(
        "  ".join(cell.ljust(w) for cell, w in zip(r[:3], widths)) + "  " + r[3] for r in rows)
