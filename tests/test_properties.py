"""Hypothesis properties of the sampler on the default grammar.

Same (seed, index) -> the same scene text, whatever sampler object or history; scene i of seed s
does not depend on how many scenes are sampled or where the run starts; every sampled scene
matches the schema and passes the independent checker (``scene_check``).
"""

from __future__ import annotations

import functools
import json
import sys
import tempfile
from pathlib import Path

import jsonschema
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scene_check import check_scene  # noqa: E402

from tpadsl.workflow import sample_many  # noqa: E402
from tpadsl.compiler import compile_file  # noqa: E402
from tpadsl.sampler import Sampler  # noqa: E402
from tpadsl.scene import dumps  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
GRAMMAR = "grammar/tpa_net.tpa"
SCHEMA_PATH = REPO / "tpadsl" / "schemas" / "scene.schema.json"

SETTINGS = settings(deadline=None, max_examples=100, suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(min_value=0, max_value=2**63 - 1)
indices = st.integers(min_value=0, max_value=10**7)


@functools.lru_cache(maxsize=None)
def program(slot: str):
    """A separately compiled program per use (a Sampler writes into its program's IR, see test_sample)."""
    return compile_file(REPO / GRAMMAR)


@functools.lru_cache(maxsize=None)
def sampler(slot: str) -> Sampler:
    return Sampler(program(slot), source=GRAMMAR)


@functools.lru_cache(maxsize=None)
def validator():
    return jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text(encoding="utf-8")))


@SETTINGS
@given(seed=seeds, index=indices, other=st.lists(st.tuples(seeds, indices), max_size=3))
def test_same_seed_and_index_give_the_same_text(seed, index, other):
    a = dumps(sampler("a").sample(seed=seed, index=index))
    # another sampler object, which has sampled other scenes first
    b_sampler = sampler("b")
    for s, i in other:
        b_sampler.sample(seed=s, index=i)
    b = dumps(b_sampler.sample(seed=seed, index=index))
    assert a == b
    assert dumps(sampler("a").sample(seed=seed, index=index)) == a


@settings(deadline=None, max_examples=20, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(min_value=0, max_value=2**32 - 1), index=st.integers(min_value=0, max_value=10**5),
       before=st.tuples(st.integers(0, 12), st.integers(0, 12)),
       after=st.tuples(st.integers(1, 12), st.integers(1, 12)))
def test_scene_i_does_not_depend_on_n_or_start(seed, index, before, after):
    texts = []
    for b, a in zip(before, after):
        start = max(0, index - b)
        count = index - start + a
        with tempfile.TemporaryDirectory() as d:
            report = sample_many(program("batch"), source=GRAMMAR, seed=seed, start=start, count=count, output=d)
            assert report["written"] == count, report["failed"]
            texts.append((Path(d) / f"scene_{index:06d}.json").read_text(encoding="utf-8"))
    assert texts[0] == texts[1]
    assert texts[0] == dumps(sampler("a").sample(seed=seed, index=index))


@SETTINGS
@given(seed=seeds, index=indices)
def test_every_sampled_scene_is_sound(seed, index):
    scene = json.loads(dumps(sampler("a").sample(seed=seed, index=index)))  # the file's form
    errors = [f"{'/'.join(map(str, e.path))}: {e.message}" for e in validator().iter_errors(scene)]
    assert not errors, errors[:3]
    assert (scene["seed"], scene["index"]) == (seed, index)
    problems = check_scene(scene)
    assert not problems, problems

