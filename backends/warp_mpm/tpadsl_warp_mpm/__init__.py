"""Warp MLS-MPM simulator backend for tpadsl (entry point ``warp-mpm``, family ``mpm``).

Importing this package imports neither warp nor numpy-heavy modules; the solver
(:mod:`tpadsl_warp_mpm.solver`) and kernels (:mod:`tpadsl_warp_mpm.kernels`) are imported by
:meth:`SimulatorWarpMpm.prepare` / :meth:`~SimulatorWarpMpm.run`. See docs/mpm.md.
"""

__version__ = "0.1.0"

__all__ = ["SimulatorWarpMpm", "__version__"]


def __getattr__(name):
    if name == "SimulatorWarpMpm":
        from .simulator import SimulatorWarpMpm

        return SimulatorWarpMpm
    raise AttributeError(name)
