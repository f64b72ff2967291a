"""Hostile imports (issue 16, item 4): an ``import`` resolves only inside the declared roots, never
reads a device, FIFO or /proc entry, reads at most the size limit, and an error never echoes the
content of a file that is not a .tpa source."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tpadsl.compiler import compile_file, compile_source
from tpadsl.errors import TpaError, TpaErrorGroup
try:
    from tpadsl.limits import MAX_SOURCE_BYTES
except ImportError:     # before the limits existed: the documented value
    MAX_SOURCE_BYTES = 1 << 20

ROOT = Path(__file__).resolve().parent.parent
SECRET = "hostile-secret-5f2c9e"
GOOD = (ROOT / "tests" / "golden" / "recursive.tpa").read_text(encoding="utf-8")   # a valid program


def _errors(exc: TpaError) -> list:
    return exc.errors if isinstance(exc, TpaErrorGroup) else [exc]


def _compile_error(path, **kw) -> TpaError:
    with pytest.raises(TpaError) as info:
        compile_file(path, **kw)
    return info.value


def _everything(exc: TpaError) -> str:
    return str(exc) + "\n" + exc.render()


def _importer(tmp_path: Path, target: str) -> Path:
    d = tmp_path / "proj"
    d.mkdir(exist_ok=True)
    main = d / "main.tpa"
    main.write_text(f'import "{target}"\n' + GOOD, encoding="utf-8")
    return main


def test_proc_environ_is_never_read_or_quoted(tmp_path, monkeypatch):
    monkeypatch.setenv("TPADSL_TEST_SECRET", SECRET)
    err = _compile_error(_importer(tmp_path, "/proc/self/environ"))
    text = _everything(err)
    assert SECRET not in text
    assert "cannot import" in text or "outside the import roots" in text


@pytest.mark.parametrize("target", ["/etc/passwd", "../../../../../../etc/passwd", "/dev/zero"])
def test_paths_outside_the_roots_are_refused(tmp_path, target):
    err = _compile_error(_importer(tmp_path, target))
    assert "root:" not in _everything(err)
    assert "cannot import" in _everything(err)


def test_dotdot_out_of_the_tree_is_refused_but_subdirectories_work(tmp_path):
    outside = tmp_path / "outside.tpa"
    outside.write_text(f"const {SECRET.replace('-', '_')} = 1\n", encoding="utf-8")
    err = _compile_error(_importer(tmp_path, "../outside.tpa"))
    assert "outside the import roots" in _everything(err)
    sub = tmp_path / "proj" / "lib"
    sub.mkdir(parents=True)
    (sub / "x.tpa").write_text("const x = 2\n", encoding="utf-8")
    compile_file(_importer(tmp_path, "lib/x.tpa"))
    compile_file(_importer(tmp_path, "../outside.tpa"), search_path=[tmp_path])   # -I makes it a root


def test_tpadsl_path_is_a_root(tmp_path, monkeypatch):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "shared.tpa").write_text("const s = 3\n", encoding="utf-8")
    monkeypatch.setenv("TPADSL_PATH", str(lib))
    compile_file(_importer(tmp_path, "shared.tpa"))


def test_symlink_out_of_the_tree_is_refused(tmp_path):
    secret = tmp_path / "secret.tpa"
    secret.write_text(f'const x = "{SECRET}"\n', encoding="utf-8")
    main = _importer(tmp_path, "link.tpa")
    os.symlink(secret, main.parent / "link.tpa")
    err = _compile_error(main)
    assert "outside the import roots" in _everything(err)


def test_fifo_import_does_not_hang(tmp_path):
    main = _importer(tmp_path, "pipe.tpa")
    os.mkfifo(main.parent / "pipe.tpa")
    code = ("import sys; from tpadsl.compiler import compile_file\n"
            "try:\n compile_file(sys.argv[1])\nexcept Exception as e: print(type(e).__name__, e)\n")
    r = subprocess.run([sys.executable, "-c", code, str(main)], capture_output=True, text=True, timeout=60)
    assert "not a regular file" in r.stdout, r.stdout + r.stderr


def test_non_tpa_imports_are_refused(tmp_path):
    (tmp_path / "proj").mkdir()
    (tmp_path / "proj" / "notes.txt").write_text(f"{SECRET}\n", encoding="utf-8")
    err = _compile_error(_importer(tmp_path, "notes.txt"))
    assert SECRET not in _everything(err)
    assert "imports name .tpa files" in _everything(err)


def test_a_top_level_file_that_is_not_tpa_is_not_quoted(tmp_path):
    f = tmp_path / "credentials.cfg"
    f.write_text(f"password = {SECRET} !!\n", encoding="utf-8")
    err = _compile_error(f)
    assert SECRET not in _everything(err)
    assert "not a .tpa program" in str(err)


def test_oversized_import_is_refused_without_reading_it_all(tmp_path):
    main = _importer(tmp_path, "big.tpa")
    with open(main.parent / "big.tpa", "wb") as fh:
        fh.truncate(MAX_SOURCE_BYTES + 1)   # sparse: cheap to make
    err = _compile_error(main)
    assert "more than the limit" in str(err)


def test_invalid_utf8_has_a_position(tmp_path):
    f = tmp_path / "bad.tpa"
    f.write_bytes(b'grammar g version "1"\nconst c = "\xff\xfe"\n')
    err = _compile_error(f)
    assert f"{f}:2:12: invalid UTF-8" in str(err)


def test_one_bad_token_gives_bounded_error_output(tmp_path):
    line = "const x = " + "a" * 5_000_000 + " $"
    with pytest.raises(TpaError) as info:
        compile_source(line, filename="big.tpa")
    out = info.value.render({"big.tpa": line})
    assert len(out) < 5000, len(out)


def test_packaged_grammar_still_imports(tmp_path):
    main = tmp_path / "ext.tpa"
    main.write_text((ROOT / "examples" / "honey_bounce.tpa").read_text(encoding="utf-8"), encoding="utf-8")
    compile_file(main)


def test_error_quotes_read_with_the_source_limit():
    from tpadsl import files, limits
    assert files._QUOTE_LIMIT == limits.MAX_SOURCE_BYTES
