"""Error cases: every file in tests/errors/ is one malformed grammar.

The first line of each case states the error it must raise::

    # expect: 7:12: unknown feature 'velocity_dir'
    # expect: _imports/other.tpa:2:1: import cycle     (an error located in another file)

that is ``[file:]line:col: message substring``; the file is relative to tests/errors/ and is the
case itself when left out. Helper files that cases import live in tests/errors/_imports/.
The file name's prefix names the error class the compiler must raise.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tpadsl import cli
from tpadsl.compiler import compile_file, compile_source
from tpadsl.errors import (TpaCycleError, TpaError, TpaErrorGroup, TpaNameError, TpaSyntaxError, TpaTypeError,
                           TpaUnsatisfiableError)

ROOT = Path(__file__).resolve().parent.parent
ERRORS = ROOT / "tests" / "errors"
CASES = sorted(ERRORS.glob("*.tpa"))
EXPECT = re.compile(r"#\s*expect:\s*(?:(?P<file>[^:\s]+\.tpa):)?(?P<line>\d+):(?P<col>\d+):\s*(?P<msg>.+?)\s*$")
CLASSES = {
    "syntax": TpaSyntaxError, "unknown": TpaNameError, "duplicate": TpaNameError, "type": TpaTypeError,
    "cycle": TpaCycleError, "infeasible": TpaUnsatisfiableError,
}


def _expectation(case: Path):
    first = case.read_text(encoding="utf-8").splitlines()[0]
    m = EXPECT.fullmatch(first)
    assert m, f"{case.name}: the first line must be '# expect: [file:]line:col: message', got {first!r}"
    where = (ERRORS / m["file"]) if m["file"] else case
    return where.resolve(), int(m["line"]), int(m["col"]), m["msg"]


def _compile_error(rel: str) -> TpaError:
    try:
        compile_file(rel)
    except TpaError as e:
        return e
    except Exception as e:  # noqa: BLE001 - the point of the test: no other exception may escape
        pytest.fail(f"compiling {rel} raised {type(e).__name__}, not a TpaError: {e}")
    pytest.fail(f"{rel} compiled without error")


def _errors(e: TpaError) -> list[TpaError]:
    return list(e.errors) if isinstance(e, TpaErrorGroup) else [e]


def test_there_are_enough_cases():
    assert len(CASES) >= 24
    assert {c.name.split("_")[0] for c in CASES} == set(CLASSES)


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_error_case(case: Path, monkeypatch):
    monkeypatch.chdir(ROOT)  # spans then hold paths relative to the repository root
    where, line, col, msg = _expectation(case)
    err = _compile_error(str(case.relative_to(ROOT)))
    errors = _errors(err)
    for e in errors:
        assert e.span is not None and e.span.line >= 1 and e.span.col >= 1, f"error without a position: {e}"
    hits = [e for e in errors
            if Path(e.span.file).resolve() == where and (e.span.line, e.span.col) == (line, col) and msg in e.message]
    assert hits, (f"expected {where.name}:{line}:{col}: ...{msg}...; got:\n" + "\n".join(map(str, errors)))
    hit = hits[0]

    want = CLASSES[case.name.split("_")[0]]
    assert isinstance(hit, want), f"{type(hit).__name__} is not a {want.__name__}"
    if want is TpaNameError and case.name.startswith("unknown_"):
        assert "did you mean" in str(hit)

    # Rendered like a compiler: file:line:col: error: message, the source line, a caret under the column.
    rendered = hit.render().splitlines()
    assert rendered[0].startswith(f"{hit.span.file}:{line}:{col}: error: {hit.message}")
    source_line = where.read_text(encoding="utf-8").splitlines()[line - 1]
    assert rendered[1] == "    " + source_line
    assert rendered[2].index("^") == 4 + col - 1
    assert set(rendered[2].strip()) <= {"^", "~"}
    whole = err.render()
    assert "\n".join(rendered) in whole
    if isinstance(err, TpaErrorGroup):
        assert whole.endswith(f"{len(err.errors)} errors found")


def test_group_reports_several_errors_in_source_order(monkeypatch, tmp_path):
    text = (ERRORS / "unknown_function.tpa").read_text(encoding="utf-8")
    text = text.replace("less_eq(fixed", "less_eqq(fixed")  # a second, independent error
    path = tmp_path / "two.tpa"
    path.write_text(text, encoding="utf-8")
    err = _compile_error(str(path))
    assert isinstance(err, TpaErrorGroup)
    lines = [(e.span.line, e.span.col) for e in err.errors]
    assert lines == sorted(lines) and len(lines) == 2
    assert "unknown function 'unifrom'" in err.errors[0].message
    assert "unknown constraint kind 'less_eqq'" in err.errors[1].message


def test_render_quotes_the_compiled_text_not_the_file_on_disk(monkeypatch):
    monkeypatch.chdir(ROOT)
    rel = "tests/errors/unknown_symbol.tpa"
    text = (ROOT / rel).read_text(encoding="utf-8").replace("-> Bal+", "->   Bal+")  # edited in memory only
    with pytest.raises(TpaError) as info:
        compile_source(text, filename=rel)
    rendered = info.value.render()
    assert f"{rel}:3:23: error: unknown symbol 'Bal'" in rendered
    assert "    production Scene ->   Bal+ [1..2]\n" + " " * (4 + 22) + "^~~" in rendered


# ---- the command line ---------------------------------------------------------------------------
def test_cli_check_bad_file(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    rel = "tests/errors/unknown_symbol.tpa"
    assert cli.main(["check", rel]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert f"{rel}:3:21: error: unknown symbol 'Bal' (did you mean 'Ball'?)" in err
    assert "    production Scene -> Bal+ [1..2]" in err
    assert "\n" + " " * (4 + 20) + "^~~\n" in err + "\n"
    assert "Traceback" not in err


def test_cli_check_syntax_error(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert cli.main(["check", "tests/errors/syntax_unterminated_string.tpa"]) == 1
    _, err = capsys.readouterr()
    assert "tests/errors/syntax_unterminated_string.tpa:8:19: error: unterminated string" in err


def test_cli_check_good_file(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert cli.main(["check", "grammar/tpa_net.tpa"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("grammar/tpa_net.tpa: ok:")
    assert "error" not in err


def test_cli_check_missing_file(capsys, tmp_path):
    assert cli.main(["check", str(tmp_path / "nope.tpa")]) == 1
    _, err = capsys.readouterr()
    assert "error: cannot read" in err
