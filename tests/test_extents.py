"""True extents (issue 11): the table the default grammar imports is what the shape library draws,
and `tpadsl assets extents` measures mesh-folder shapes from their files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tpadsl.assets import Library, shapes
from tpadsl.assets.errors import AssetError
from tpadsl.assets.extents import measure, table_text

REPO = Path(__file__).resolve().parents[1]


def _table(text):
    """{id: extents} read back from a table's text (independently of the .tpa parser)."""
    out = {}
    for line in text.splitlines():
        line = line.strip()
        if line.startswith('"'):
            sid, _, rest = line[1:].partition('":')
            out[sid] = tuple(float(x) for x in rest.strip().strip("[]").split(","))
    return out


def test_default_table_is_what_the_shapes_are():
    text = (REPO / "grammar" / "shape_extents.tpa").read_text(encoding="utf-8")
    table = _table(text)
    assert set(table) == set(shapes.builtin_ids())
    for sid, ext in table.items():
        lo, hi = shapes.generate(sid).bounds
        assert ext == tuple(float(x) for x in hi - lo), sid          # exact, not approximate
        assert max(ext) == pytest.approx(1.0, abs=1e-12)
    assert table["gen:torus"][1] == pytest.approx(0.3)                 # a flat torus is flat
    assert text == table_text(measure(shapes.builtin_ids()))           # regenerating changes nothing


def test_mesh_folder_shapes_are_measured(tmp_path):
    import trimesh
    trimesh.creation.box(extents=(2.0, 1.0, 0.5)).export(tmp_path / "slab.stl")
    lib = Library(folders=[tmp_path], roots=[tmp_path])
    ext = measure(["mesh:slab"], lib)["mesh:slab"]
    assert ext == pytest.approx((1.0, 0.5, 0.25))


def test_cli_writes_a_table(tmp_path):
    out = tmp_path / "ext.tpa"
    r = subprocess.run([sys.executable, "-m", "tpadsl.cli", "assets", "extents", "gen:torus", "cube", "-o", out,
                        "--name", "my_ext"], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert r.returncode == 0, r.stderr
    text = out.read_text(encoding="utf-8")
    assert "table my_ext : vec3 {" in text and set(_table(text)) == {"gen:torus", "cube"}
    bad = subprocess.run([sys.executable, "-m", "tpadsl.cli", "assets", "extents", "gen:nope"],
                         capture_output=True, text=True, cwd=REPO, timeout=120)
    assert bad.returncode == 1 and "did you mean" in bad.stderr


def test_bad_table_name_is_refused():
    with pytest.raises(AssetError):
        table_text({"cube": (1.0, 1.0, 1.0)}, name="1bad")
