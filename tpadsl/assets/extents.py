"""True extents: each shape's canonical axis-aligned bounding box, written as a `.tpa` table.

A shape's *canonical* mesh (:func:`tpadsl.assets.normalize.canonicalize`: up axis to +y, AABB
centred, largest extent 1) has extents ``[ex, ey, ez]`` with ``max = 1``. A grammar that sizes an
object as ``shape_extents[shape] * s`` makes ``binds.size`` the placed mesh's real AABB (largest
extent ``s``), so the placement scale is exactly ``s`` (:func:`normalize.placement`) and "on the
ground" (``y = size.y / 2``) means that the lowest point touches the floor: a flat torus
(``[1, 0.3, 1]``) lies on it instead of floating 0.35 s above it.

Generated shapes are measured from the meshes :mod:`.shapes` makes (so they are exact for what the
backends draw); mesh folders, ``file:`` ids and Thingi10K files are measured from their files
(``tpadsl assets extents mesh:chair thingi10k:12345 -o my_extents.tpa``). The output is a `.tpa`
file with one ``table`` that a grammar imports (``import "shape_extents.tpa"``):

    table shape_extents : vec3 {
      "cube": [1.0, 1.0, 1.0]
      "gen:torus": [1.0, 0.30000000000000004, 1.0]
    }
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import AssetError

TABLE_NAME = "shape_extents"
_NAME = re.compile(r"^[A-Za-z_][A-Za-z_0-9]*$")


def measure(shape_ids, library=None) -> dict[str, tuple[float, float, float]]:
    """{shape id: canonical extents} (largest component 1) for every id, in the given order."""
    from .prepare import _default_library, canonical
    library = library or _default_library()
    out = {}
    for sid in shape_ids:
        _src, can, _h = canonical(sid, library)
        lo, hi = can.bounds
        ext = tuple(float(x) for x in (hi - lo))
        if not all(e > 0.0 for e in ext):
            raise AssetError(f"shape '{sid}' is flat (extents {list(ext)}): it has no volume to place")
        out[sid] = ext
    return out


def table_text(extents: dict, *, name: str = TABLE_NAME, note: str = "") -> str:
    """The `.tpa` text of a ``table`` holding ``extents`` (exact float reprs)."""
    if not _NAME.match(name):
        raise AssetError(f"'{name}' is not a valid table name (letters, digits, _; not starting with a digit)")
    lines = ["# Canonical extents of each shape (its AABB with the largest extent 1), measured by",
             "# `tpadsl assets extents`; do not edit by hand, re-run it when a shape changes."]
    if note:
        lines.append(f"# {note}")
    lines.append(f"table {name} : vec3 {{")
    for sid, ext in extents.items():
        if '"' in sid or "\\" in sid:
            raise AssetError(f"shape id {sid!r} cannot be written in a .tpa string")
        lines.append(f'  "{sid}": [{ext[0]!r}, {ext[1]!r}, {ext[2]!r}]')
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_table(path, extents: dict, *, name: str = TABLE_NAME, note: str = "") -> Path:
    from ..scene import write_atomic
    p = Path(path)
    write_atomic(p, table_text(extents, name=name, note=note))
    return p
