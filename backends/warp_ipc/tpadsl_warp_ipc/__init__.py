"""Incremental Potential Contact simulator backend for tpadsl (entry point ``warp-ipc``,
family ``ipc``): elastic and rigid solids with intersection-free contact. See docs/ipc.md.

Importing this package imports nothing heavy; the solver modules load in
:meth:`SimulatorWarpIpc.run`.
"""

__version__ = "0.1.0"

__all__ = ["SimulatorWarpIpc", "__version__"]


def __getattr__(name):
    if name == "SimulatorWarpIpc":
        from .simulator import SimulatorWarpIpc

        return SimulatorWarpIpc
    raise AttributeError(name)
