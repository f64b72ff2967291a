"""tpadsl: a declarative grammar, compiler and sampler for text-to-physics-animation datasets.

The stages, one public function each::

    module  = tpadsl.parse(text, filename="scene.tpa")
    program = tpadsl.compile_file("grammar/tpa_net.tpa")
    scene   = tpadsl.sample(program, seed=0, index=0)

``import tpadsl`` imports no simulator or renderer (warp, bpy).
"""

__version__ = "0.1.0"

from .errors import TpaError  # noqa: E402

__all__ = ["__version__", "TpaError", "parse", "compile_file", "compile_source", "sample"]


def __getattr__(name):
    # Stages are imported on first use so that `import tpadsl` stays cheap.
    if name == "parse":
        from .parse import parse
        return parse
    if name in ("compile_file", "compile_source"):
        from . import compile as _c
        return getattr(_c, name)
    if name == "cache_dir":
        from .paths import cache_dir
        return cache_dir
    if name == "sample":
        from .sample import sample
        return sample
    raise AttributeError(name)
