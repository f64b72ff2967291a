"""The scene sampler (paper, "Scenario Sample Process").

For scene ``index`` of ``seed``: expand the parse tree; then, per attempt, draw every feature's
label top-down (dependent features after the features they depend on) and its value; choose a
dynamic model the objects allow, its variants, a relation and the roles; apply the constraints,
resampling non-criteria operands until all hold; place objects inside the domain without
overlaps; give every moved value the label it now falls in. A scene's random stream depends
only on (seed, index), so scene i is the same whatever N or the number of workers.
"""

from .core import MAX_ATTEMPTS, Sampler, sample
from .plans import Obj

__all__ = ["MAX_ATTEMPTS", "Obj", "Sampler", "sample"]
