"""Scenes true to their labels (issue 11): the independent checker ``truth_check`` passes on every
scene the default grammar samples (a few hundred here; ``bench/truth_report.py`` runs 2,000), and
the checker itself finds each kind of falsehood planted in a good scene."""

from __future__ import annotations

import copy
import sys
from collections import Counter
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from truth_check import truth_check, truth_violations  # noqa: E402

N = 300


@pytest.fixture(scope="module")
def program():
    from tpadsl.workflow import default_grammar, load_program
    return load_program(default_grammar())


@pytest.fixture(scope="module")
def scenes(program):
    try:
        from tpadsl.sampler import Sampler
    except ImportError:  # before the module split
        from tpadsl.sample import Sampler
    s = Sampler(program)
    return [s.sample(seed=7, index=i) for i in range(N)]


def test_every_sampled_scene_is_true(scenes, program):
    bad, unchecked = {}, 0
    for i, sc in enumerate(scenes):
        v, u = truth_check(sc, program.ir)
        unchecked += u
        if v:
            bad[i] = v
    counts = Counter(c for v in bad.values() for c, _ in v)
    shown = "; ".join(f"scene {i}: {v[0][1]}" for i, v in list(bad.items())[:5])
    assert not bad, f"{len(bad)} of {N} scenes have false statements {dict(counts)}: {shown}"
    assert unchecked == 0                      # every label of the default grammar is bounded


def test_attempts_are_bounded(scenes):
    att = [s["attempts"] for s in scenes]
    assert max(att) <= 200 and sum(att) / len(att) < 10


def test_derived_and_unlabelled_values_occur(scenes):
    """The scenes exercise `otherwise`: diagonal directions get derived labels, positions on top
    of other objects no label."""
    labels = Counter()
    for sc in scenes:
        for o in sc["objects"]:
            labels[o["bind_labels"]["velocity_direction"]] += 1
            labels["pos:" + str(o["bind_labels"]["position"])] += 1
    assert any("+" in str(k) for k in labels), labels
    assert labels["pos:None"] > 0, labels


def _first(scenes, pred):
    for sc in scenes:
        if pred(sc):
            return copy.deepcopy(sc)
    pytest.skip("no scene of the kind needed")


def _obj(sc, oid):
    return next(o for o in sc["objects"] if o["id"] == oid)


def _node(sc, oid):
    stack = [sc["tree"]]
    while stack:
        n = stack.pop()
        if n["id"] == oid:
            return n
        stack += n.get("children", [])


def _kinds(sc, program):
    return {c for c, _ in truth_violations(sc, program.ir)}


def test_checker_finds_a_value_outside_its_label(scenes, program):
    sc = _first(scenes, lambda s: True)
    sub = sc["dynamic"]["roles"]["sub"]
    rec = _node(sc, sub)["attributes"]["Motion"]["velocity_value"]
    rec["value"] = 99.0
    assert "label" in _kinds(sc, program)


def test_checker_finds_a_floating_object_on_the_ground(scenes, program):
    sc = _first(scenes, lambda s: any(o["bind_labels"]["position"] == "OnGround" for o in s["objects"]))
    o = next(o for o in sc["objects"] if o["bind_labels"]["position"] == "OnGround")
    o["binds"]["position"][1] += 0.01
    assert "position" in _kinds(sc, program)


def test_checker_finds_a_moving_bystander(scenes, program):
    def free(s):
        return [o for o in s["objects"] if o["id"] not in s["dynamic"]["roles"].values() and not o["static"]]
    sc = _first(scenes, lambda s: free(s))
    o = free(sc)[0]
    o["velocity"] = [1.0, 0.0, 0.0]
    assert "bystander" in _kinds(sc, program)


def test_checker_finds_a_static_object_that_must_move(scenes, program):
    sc = _first(scenes, lambda s: s["dynamic"]["model"] == "PUSH")
    _obj(sc, sc["dynamic"]["roles"]["obj"])["static"] = True
    assert "role" in _kinds(sc, program)


def test_checker_finds_a_false_on_top_of(scenes, program):
    sc = _first(scenes, lambda s: s["dynamic"]["model"] in ("JUMP", "SLIDE") and s["dynamic"]["relation"] == "from")
    _obj(sc, sc["dynamic"]["roles"]["sub"])["binds"]["position"][0] += 5.0
    assert "relation" in _kinds(sc, program)


def test_checker_finds_a_flat_torus_floating(program):
    """The placed geometry: a torus sized as an isotropic box and put at y = size / 2 floats."""
    from truth_check import placed_box
    lo, _hi = placed_box((0.4, 0.4, 0.4), (0.0, 0.2, 0.0), "gen:torus")
    assert lo[1] == pytest.approx(0.2 - 0.4 * 0.3 / 2)        # 0.14 m above the floor
    lo, _hi = placed_box((0.4, 0.12, 0.4), (0.0, 0.06, 0.0), "gen:torus")
    assert abs(lo[1]) < 1e-9                                   # true extents: it touches
