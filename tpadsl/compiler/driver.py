"""The compiler driver: load and merge files (:mod:`tpadsl.loader`), then run the passes in
order over one shared :class:`~tpadsl.compiler.context.Context`, collecting errors rather than
stopping at the first, and assemble the IR."""

from __future__ import annotations

from ..errors import ErrorSink, TpaError
from ..loader import Definitions, Loader
from ..version import __version__
from . import lexicon, names, nodes, productions, simulators
from .context import Context
from .dynamics import compile_dynamics
from .program import IR_VERSION, Program, ir_hash
from .sources import canonical_names, rename_files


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
        ir = run_passes(Context(defs, sink))
    except TpaError as e:
        sink.add(e)
        ir = None
    try:
        sink.raise_if_any()
    except TpaError as e:
        raise _with_sources(e, defs.sources)
    ir = rename_files(ir, canonical_names(list(defs.files)))   # the same hash by any import route
    ir["hash"] = ir_hash(ir)
    return Program(ir=ir, hash=ir["hash"], sources=dict(defs.sources))


def run_passes(ctx: Context) -> dict:
    """Every pass, in order, over ``ctx``; the IR (without its hash)."""
    names.resolve_constants(ctx)
    for name in ctx.d.nodes:
        nodes.flatten(ctx, name)
    nodes.feature_extensions(ctx)
    node_ir = {name: nodes.node_ir(ctx, info) for name, info in ctx.nodes.items()}
    start, symbols, counts = productions.productions(ctx)
    pools = productions.pools(ctx, counts)
    domain = names.domain(ctx)
    dynamics = compile_dynamics(ctx, pools)
    lex = lexicon.lexicon(ctx, dynamics)
    sims = simulators.simulators(ctx)
    g = ctx.d.grammar
    return {
        "format": "tpadsl.ir",
        "ir_version": IR_VERSION,
        "tool_version": __version__,
        "grammar": {"name": g.name if g else None, "version": g.version if g else None},
        "sources": list(ctx.d.files),
        "start": start,
        "domain": domain,
        "constants": {k: v["v"] for k, v in ctx.consts.items()},
        "symbols": symbols,
        "nodes": {k: v for k, v in node_ir.items() if k in symbols or "abstract" in v["tags"]},
        "pools": pools,
        "dynamics": dynamics,
        "lexicon": lex,
        "simulators": sims,
    }
