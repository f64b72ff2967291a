"""The compiler: .tpa files -> a checked, versioned JSON IR (:class:`Program`).

One module per pass, each over one shared :class:`~tpadsl.compiler.context.Context` (the symbol
table) and each collecting errors rather than stopping at the first: :mod:`.names` (constants,
domain), :mod:`.nodes` (inheritance, attributes, features, dependencies), :mod:`.productions`
(names, counts, termination, reachability), :mod:`.dynamics` (dynamic models), :mod:`.lexicon`,
:mod:`.simulators` (simulator families); :mod:`.driver` runs them. The IR is data: the sampler
reads nothing else.
"""

from .driver import compile_file, compile_source
from .program import IR_VERSION, Program, decode_ir, decode_nonfinite, encode_ir, encode_nonfinite, ir_hash

__all__ = ["compile_file", "compile_source", "Program", "IR_VERSION", "ir_hash", "encode_ir", "decode_ir",
           "encode_nonfinite", "decode_nonfinite"]
