"""tpadsl: a declarative grammar, compiler and sampler for text-to-physics-animation datasets.

The stages, one public function each::

    module  = tpadsl.parse(text, filename="scene.tpa")
    program = tpadsl.compile_file("grammar/tpa_net.tpa")
    scene   = tpadsl.sample(program, seed=0, index=0)

(modules :mod:`tpadsl.parser`, :mod:`tpadsl.compiler`, :mod:`tpadsl.sampler`; orchestration of
many scenes, captions, simulation and rendering in :mod:`tpadsl.workflow`).
``import tpadsl`` imports no simulator or renderer (warp, bpy).
"""

from .errors import TpaError
from .version import __version__

__all__ = ["__version__", "TpaError", "parse", "compile_file", "compile_source", "sample"]


def __getattr__(name):
    # Stages are imported on first use so that `import tpadsl` stays cheap. No submodule is
    # named like one of these functions, so importing a submodule never shadows one.
    if name == "parse":
        from .parser import parse
        return parse
    if name in ("compile_file", "compile_source"):
        from . import compiler
        return getattr(compiler, name)
    if name == "cache_dir":
        from .paths import cache_dir
        return cache_dir
    if name == "sample":
        from .sampler import sample
        return sample
    raise AttributeError(f"module 'tpadsl' has no attribute {name!r}")
