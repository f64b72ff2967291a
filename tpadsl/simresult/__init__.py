"""The simulation-result format: what simulators write and renderers read.

A result is a directory, by convention ``<out>/sim/`` (see :func:`result_dir`)::

    result.json           manifest, validated by tpadsl/schemas/simresult.schema.json
    constant.npz          arrays that never change: faces of constant-topology meshes,
                          vertices / positions of static objects
    frames/000000.npz     one file per frame: everything that moves

Units are SI throughout: metres, seconds, kilograms. Arrays are float32 ``(N, 3)`` for
positions, vertices and velocities [m, m/s] and int32 ``(F, 3)`` for triangle faces. Keys in
the ``.npz`` files are ``o{k}_vertices``, ``o{k}_faces``, ``o{k}_positions`` and
``o{k}_velocities`` where ``k`` is the object's index in the manifest's ``objects`` list.

:class:`SimResultWriter` writes into a hidden temporary directory next to the target and
renames it into place at :meth:`~SimResultWriter.close`, so a crash never leaves a directory
that looks like a complete result. :meth:`SimResult.open` reads lazily, one frame at a time.
See docs/backends.md for every field. Modules: :mod:`.format` (types, provenance, schema),
:mod:`.reader`, :mod:`.writer`.
"""

from .format import (CONSTANT_NAME, FORMAT_NAME, FORMAT_VERSION, MANIFEST_NAME, UNITS, MeshFrame, ObjectKind,
                     ParticleFrame, ParticleSet, Provenance, SimObject, SimResultError, Timing, Topology, hash_scene,
                     result_dir, split_particles, tool_version, validate_manifest)
from .reader import SimResult
from .writer import SimResultWriter

__all__ = ["CONSTANT_NAME", "FORMAT_NAME", "FORMAT_VERSION", "MANIFEST_NAME", "UNITS", "MeshFrame", "ObjectKind", "ParticleFrame", "ParticleSet", "Provenance", "SimObject", "SimResultError", "Timing", "Topology", "hash_scene", "result_dir", "split_particles", "tool_version", "validate_manifest", "SimResult", "SimResultWriter"]
