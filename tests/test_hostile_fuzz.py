"""Fuzzing with hostile values (issue 16, acceptance): mutated default grammars go through compile
and sample; mutated scene files through describe, replay and simulate. The properties: only the
project's errors (exit 0 or 1, never 3), every scene file written reads back (strict JSON, schema,
bounds: nothing non-finite), and nothing hangs (a per-example alarm).

``TPADSL_FUZZ_EXAMPLES`` scales the number of examples (the defaults keep CI within about a minute).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tpadsl.cli import main
from tpadsl.compiler import compile_source
from tpadsl.errors import TpaError
from tpadsl.scene import read_scene
from tpadsl.workflow import sample_many

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = ROOT / "grammar" / "tpa_net.tpa"
TPA_NET = GRAMMAR.read_text(encoding="utf-8")
SCALE = int(os.environ.get("TPADSL_FUZZ_EXAMPLES", "250")) / 250
FUZZ_GRAMMAR = settings(max_examples=max(5, int(40 * SCALE)), deadline=None, database=None,
                        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
FUZZ_SCENE = settings(max_examples=max(5, int(60 * SCALE)), deadline=None, database=None,
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
ALARM_S = 60

HOSTILE_NUMBERS = ["inf", "-inf", "1e308", "-1e308", "1e308 * 10", "1e-320", "0", "-0", "1e15", "1e30",
                   "999999999", "-1", "0.0 / 0.0", "1 / 0", "pi", "180 deg", "1e400"]
_NUMBER = re.compile(r"(?<![\w.])\d+(\.\d+)?(e-?\d+)?(?![\w.])")


@contextlib.contextmanager
def _no_hang(seconds: int = ALARM_S):
    def fire(*_):
        raise AssertionError(f"no result after {seconds} s: a hang")
    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# ---- grammars ----------------------------------------------------------------------------------------
@st.composite
def _hostile_grammar(draw) -> str:
    """The default grammar with a few numbers replaced by hostile ones."""
    spots = [m.span() for m in _NUMBER.finditer(TPA_NET)]
    text = TPA_NET
    for a, b in sorted(draw(st.lists(st.sampled_from(spots), min_size=1, max_size=3, unique=True)), reverse=True):
        text = text[:a] + f"({draw(st.sampled_from(HOSTILE_NUMBERS))})" + text[b:]
    return text


@FUZZ_GRAMMAR
@given(_hostile_grammar(), st.integers(0, 3))
def test_hostile_numbers_in_the_default_grammar(text, seed):
    with _no_hang():
        try:
            prog = compile_source(text, filename="tpa_net.tpa")
        except TpaError:
            return
        with tempfile.TemporaryDirectory() as d:
            try:
                report = sample_many(prog, source=None, seed=seed, start=0, count=3, output=d, max_attempts=20)
            except TpaError:
                return
            written = sorted(Path(d).glob("scene_*.json"))
            assert len(written) == report["written"]
            for p in written:
                read_scene(p)            # strict JSON, schema, bounds: finite and readable


# ---- scene files -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzz_scenes")
    assert main(["sample", str(GRAMMAR), "-n", "8", "-o", str(d), "-q"]) == 0
    return d


HOSTILE_VALUES = [None, True, -1, 0, 2**70, 1e308, -1e308, 1e-320, "", "x" * 10_000, "inf", "NaN", [], {},
                  [1, 2], [[[[]]]], {"a": {"b": []}}, "../../../../etc/passwd", "/dev/zero", "/proc/self/environ"]
HOSTILE_TOKENS = ["NaN", "Infinity", "-Infinity", "1e400", "-1e400", "1e308", "123456789012345678901234567890",
                  "-0", "null", "\"\"", "[]", "{}", "true"]


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


def _set(doc, path, value):
    if not path:
        return value
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return doc


@st.composite
def _hostile_scene(draw, text: str) -> str:
    how = draw(st.sampled_from(["truncate", "retype", "token", "source", "source"]))
    if how == "truncate":
        return text[:draw(st.integers(0, len(text) - 1))]
    if how == "token":
        spots = [m.span() for m in re.finditer(r"-?\d+(\.\d+)?(e[-+]?\d+)?", text)]
        a, b = draw(st.sampled_from(spots))
        return text[:a] + draw(st.sampled_from(HOSTILE_TOKENS)) + text[b:]
    doc = json.loads(text)
    if how == "source":
        return json.dumps(_set(doc, ("ir", "source"), draw(st.sampled_from(HOSTILE_VALUES + [
            "/dev/urandom", "/etc/shadow", "/proc/self/mem", "ir.json", "scene_000001.json", "a" * 5000 + ".tpa"]))))
    paths = list(_paths(doc))
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        try:
            doc = _set(doc, path, draw(st.sampled_from(HOSTILE_VALUES)))
        except (KeyError, IndexError, TypeError):
            pass
    return json.dumps(doc)


def _check_command(args, capsys) -> None:
    with _no_hang():
        rc = main(args)
    err = capsys.readouterr().err
    assert rc in (0, 1), f"{args[0]} exited {rc}: {err[-2000:]}"
    assert "internal error" not in err
    assert "root:x:" not in err


@FUZZ_SCENE
@given(data=st.data())
def test_hostile_scene_files_describe_and_replay(dataset, tmp_path_factory, capsys, data):
    src = dataset / f"scene_00000{data.draw(st.integers(0, 7))}.json"
    text = data.draw(_hostile_scene(src.read_text(encoding="utf-8")))
    d = tmp_path_factory.mktemp("fz")
    (d / "ir.json").write_bytes((dataset / "ir.json").read_bytes())
    p = d / "scene_000000.json"
    p.write_text(text, encoding="utf-8")
    _check_command(["describe", str(p), "-n", "1", "--no-synonyms"], capsys)
    _check_command(["sample", "--replay", str(p), "--check"], capsys)


@settings(max_examples=max(3, int(8 * SCALE)), deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_hostile_scene_files_simulate(dataset, tmp_path_factory, capsys, data):
    pytest.importorskip("tpadsl_warp_mpm")
    mpm = [p for p in sorted(dataset.glob("scene_*.json")) if '"simulator":"mpm"' in p.read_text()]
    if not mpm:
        pytest.skip("no MPM scene among the samples")
    text = data.draw(_hostile_scene(mpm[0].read_text(encoding="utf-8")))
    d = tmp_path_factory.mktemp("fzsim")
    p = d / "scene_000000.json"
    p.write_text(text, encoding="utf-8")
    _check_command(["simulate", str(p), "--duration", "0.02", "--set", "resolution=8"], capsys)
