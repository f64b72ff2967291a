"""Backends declare the features they read; `tpadsl check --backend` finds what a grammar lacks."""

from __future__ import annotations

from pathlib import Path

import pytest

from tpadsl.backends import FeatureUse, Simulator, load_backend_class
from tpadsl.cli import main
from tpadsl.compiler import compile_file
from tpadsl.featurecheck import feature_gaps

ROOT = Path(__file__).resolve().parents[1]
TPA_NET = ROOT / "grammar" / "tpa_net.tpa"
SMALL = ROOT / "bench" / "small.tpa"      # one Ball: no material, no environment node


class SimulatorNeedsEnv(Simulator):
    name = "needs-env"
    family = "test"
    features = (FeatureUse(on="environment", keys=("Temporal.fps",), needed=True),
                FeatureUse(on="target", keys=("bind:size",), needed=True),
                FeatureUse(on="target", keys=("Look.gloss",)))

    def run(self, scene, *, out_dir, device):  # pragma: no cover - never run
        raise NotImplementedError


def test_the_two_backends_declare_what_they_read():
    for name in ("warp-mpm", "blender"):
        cls = load_backend_class(name)
        assert cls.features and all(isinstance(u, FeatureUse) for u in cls.features)
        assert any(u.needed and "bind:position" in u.keys for u in cls.features)


def test_default_grammar_has_everything_mpm_needs():
    gaps = feature_gaps(compile_file(TPA_NET).ir, load_backend_class("warp-mpm"))
    assert not [g for g in gaps if g.use.needed]


def test_a_missing_material_is_reported_for_mpm():
    gaps = feature_gaps(compile_file(SMALL).ir, load_backend_class("warp-mpm"))
    needed = [g for g in gaps if g.use.needed]
    assert [(g.node, g.use.keys) for g in needed] == [("Ball", ("bind:material", "Physics.material"))]
    assert needed[0].message().startswith("bench/small.tpa:") or "small.tpa" in needed[0].message()


def test_missing_nodes_and_optional_features():
    gaps = feature_gaps(compile_file(SMALL).ir, SimulatorNeedsEnv)
    assert [(g.node, g.use.keys[0], g.use.needed) for g in gaps] == [
        (None, "Temporal.fps", True), ("Ball", "Look.gloss", False)]
    assert "no environment node" in gaps[0].message()
    assert "uses its default" in gaps[1].message()


def test_check_command_exit_codes(capsys):
    assert main(["check", str(TPA_NET), "--backend", "mpm"]) == 0
    assert "ok for backend 'warp-mpm'" in capsys.readouterr().out
    assert main(["check", str(SMALL), "--backend", "mpm"]) == 1
    err = capsys.readouterr().err
    assert "error:" in err and "node Ball lacks bind material or Physics.material" in err
    assert main(["check", str(TPA_NET), "--backend", "mmp"]) == 1
    assert "did you mean" in capsys.readouterr().err


def test_feature_use_checks_its_site():
    with pytest.raises(ValueError):
        FeatureUse(on="objects", keys=("Shape.shape",))
