"""The shipped JSON Schema of the IR (tpadsl/schemas/ir.schema.json) holds for every IR the
compiler writes, and rejects broken ones."""

from __future__ import annotations

import copy
import json
from importlib import resources
from pathlib import Path

import jsonschema
import pytest

from tpadsl.compiler import compile_file

ROOT = Path(__file__).resolve().parents[1]
GRAMMARS = [ROOT / "grammar" / "tpa_net.tpa", ROOT / "bench" / "small.tpa",
            *sorted((ROOT / "examples").glob("*.tpa")), *sorted((ROOT / "tests" / "golden").glob("*.tpa"))]


@pytest.fixture(scope="module")
def validator():
    schema = json.loads(resources.files("tpadsl.schemas").joinpath("ir.schema.json").read_text("utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("grammar", GRAMMARS, ids=lambda p: p.name)
def test_compiled_ir_matches_the_schema(grammar, validator, monkeypatch):
    monkeypatch.chdir(ROOT)
    doc = json.loads(compile_file(grammar.relative_to(ROOT)).to_json())
    errors = [f"{'/'.join(map(str, e.path))}: {e.message[:200]}" for e in validator.iter_errors(doc)]
    assert not errors, errors[:5]


def test_golden_snapshots_match_the_schema(validator):
    for f in sorted((ROOT / "tests" / "golden").glob("*.ir.json")):
        assert not list(validator.iter_errors(json.loads(f.read_text(encoding="utf-8")))), f.name


@pytest.mark.parametrize("edit", [
    lambda ir: ir.pop("nodes"),
    lambda ir: ir.update(extra=1),
    lambda ir: next(iter(ir["nodes"].values()))["features"][0]["labels"][0]["expr"].update(k="bogus"),
    lambda ir: next(iter(ir["nodes"].values())).update(span="no position"),
    lambda ir: next(iter(ir["symbols"].values()))["children"][0].update(prob=2.0),
])
def test_broken_ir_is_rejected(edit, validator, monkeypatch):
    monkeypatch.chdir(ROOT)
    doc = json.loads(compile_file("grammar/tpa_net.tpa").to_json())
    bad = copy.deepcopy(doc)
    edit(bad)
    assert list(validator.iter_errors(bad))


def test_a_malformed_ir_file_is_bad_input_not_a_crash(tmp_path, monkeypatch):
    """An IR file is input: one edited into the wrong shape, its hash recomputed so that it looks
    unedited, is refused with the schema's complaint (exit 1), never an internal error (exit 3)."""
    from tpadsl.cli import main
    from tpadsl.compiler.program import ir_hash
    monkeypatch.chdir(ROOT)
    doc = json.loads(compile_file("grammar/tpa_net.tpa").to_json())
    doc["nodes"]["TargetObj"]["features"][0]["labels"] = "not a list"
    doc["hash"] = ir_hash(doc)
    bad = tmp_path / "ir.json"
    bad.write_text(json.dumps(doc), encoding="utf-8")
    assert main(["sample", str(bad), "-n", "1", "-o", str(tmp_path / "out"), "-q"]) == 1
