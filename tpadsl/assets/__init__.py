"""Shapes and simulation-ready geometry: shape library, tet meshes, particles, SDF colliders.

Entry points (see ``docs/assets.md``)::

    from tpadsl.assets import prepare_object, prepare_scene
    tet = prepare_object(scene["objects"][0], scene=scene, kind="tet")      # IPC
    ps = prepare_object(scene["objects"][0], scene=scene, kind="particles", spacing=0.01)  # MPM
    col = prepare_object(scene["objects"][2], scene=scene, kind="sdf")      # static collider
    surf = prepare_object(scene["objects"][0], scene=scene, kind="surface") # renderer

Importing this package imports neither warp nor pytetwild nor trimesh: they load on first use.
"""

from .cache import ArtifactCache, artefact_key, tool_versions
from .errors import (AssetError, AssetToolError, MeshDegenerateError, MeshLoadError, MeshPathError,
                     UnknownShapeError)
from .library import Library, MeshFolder, ShapeSource, Thingi10K, load_mesh_file
from .normalize import Placement, canonicalize, placement
from .particles import Particles
from .prepare import (KINDS, ObjectSpec, Prepared, SurfaceMesh, default_kinds, object_spec, prepare_object,
                      prepare_scene, scene_objects)
from .sdf import SdfGrid
from .shapes import builtin_ids
from .tetra import QUALITY, TetMesh, TetQuality, ftetwild_calls

__all__ = [
    "ArtifactCache", "artefact_key", "tool_versions",
    "AssetError", "AssetToolError", "MeshDegenerateError", "MeshLoadError", "MeshPathError", "UnknownShapeError",
    "Library", "MeshFolder", "ShapeSource", "Thingi10K", "load_mesh_file",
    "Placement", "canonicalize", "placement", "Particles", "SdfGrid", "TetMesh", "TetQuality", "QUALITY",
    "ftetwild_calls", "builtin_ids",
    "KINDS", "ObjectSpec", "Prepared", "SurfaceMesh", "default_kinds", "object_spec", "prepare_object",
    "prepare_scene", "scene_objects",
]
