"""`tpadsl simulate` runs a scene's simulator family and writes a result the renderer can read."""

from __future__ import annotations

from pathlib import Path

import pytest

from tpadsl.workflow import sample_many
from tpadsl.cli import main
from tpadsl.compiler import compile_file
from tpadsl.simresult import SimResult

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_writes_a_result_and_refuses_to_overwrite(tmp_path, capsys):
    pytest.importorskip("tpadsl_warp_mpm")
    prog = compile_file(ROOT / "grammar" / "tpa_net.tpa")
    sample_many(prog, source=None, seed=0, start=0, count=20, output=tmp_path)
    scene = next(p for p in sorted(tmp_path.glob("scene_*.json")) if '"simulator":"mpm"' in p.read_text())
    args = ["simulate", str(scene), "--duration", "0.25", "--set", "resolution=24"]
    assert main(args) == 0
    res = SimResult.open(tmp_path / scene.stem / "sim")
    assert res.n_frames >= 2 and res.objects
    assert main(args) == 0 and "result exists" in capsys.readouterr().err
    assert main(args + ["--set", "nonsense"]) == 2


def test_simulate_reports_a_family_with_no_backend(tmp_path, capsys):
    prog = compile_file(ROOT / "grammar" / "tpa_net.tpa")
    sample_many(prog, source=None, seed=0, start=0, count=20, output=tmp_path)
    scene = next(p for p in sorted(tmp_path.glob("scene_*.json")) if '"simulator":"ipc"' in p.read_text())
    assert main(["simulate", str(scene)]) == 1
    assert "ipc" in capsys.readouterr().err
