"""The README's Python example runs as written, and does what its comments say."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def _called_names(code: str) -> set[str]:
    """Dotted names of everything the code calls (``tpadsl.parse``, ``Sampler``, ...)."""
    out = set()
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Call):
            out.add(ast.unparse(node.func))
    return out


def test_the_readme_has_a_python_example():
    assert _python_blocks()


@pytest.mark.parametrize("code", _python_blocks())
def test_readme_python_example_runs(code, monkeypatch):
    monkeypatch.chdir(ROOT)
    env: dict = {}
    exec(compile(code, str(README), "exec"), env)  # noqa: S102 - the point of the test
    called = _called_names(code)
    for name in ("tpadsl.parse", "tpadsl.compile_file", "tpadsl.sample"):
        assert name in called, f"the README example no longer shows {name}"
    import tpadsl
    from tpadsl.ast import Module
    from tpadsl.compiler import Program
    from tpadsl.scene import dumps
    assert isinstance(env["module"], Module)
    assert isinstance(env["program"], Program) and env["program"].hash.startswith("sha256:")
    assert env["program"].hash == tpadsl.compile_source(env["text"], filename="grammar/tpa_net.tpa").hash
    # the comment says scenes[7] == scene: same seed and index, same bytes
    assert dumps(env["scenes"][7]) == dumps(env["scene"])
    assert env["scene"]["seed"] == 0 and env["scene"]["index"] == 7
    assert "Scene.from_json" in called and dumps(env["typed"].to_json()) == dumps(env["scene"])
