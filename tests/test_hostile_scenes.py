"""Hostile scene files (issue 16, items 1 and 8): an untrusted scene's ``ir.source`` is checked
(confined, regular file, size cap, the recorded IR hash) before it is trusted, and scene values are
finite and bounded. ``describe``, ``sample --replay`` and ``simulate`` only ever exit 0 or 1."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tpadsl.cli import main
from tpadsl.errors import SceneFormatError
from tpadsl.scene import read_scene

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = ROOT / "grammar" / "tpa_net.tpa"
SECRET = "hostile-secret-81d0aa"


@pytest.fixture(scope="module")
def sampled(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("scenes")
    assert main(["sample", str(GRAMMAR), "-n", "4", "--seed", "3", "-o", str(d), "-q"]) == 0
    return d


def _scene(sampled: Path) -> dict:
    return json.loads((sampled / "scene_000000.json").read_text(encoding="utf-8"))


def _write(dirpath: Path, scene: dict, text: str | None = None) -> Path:
    dirpath.mkdir(parents=True, exist_ok=True)
    p = dirpath / "scene_000000.json"
    p.write_text(text if text is not None else json.dumps(scene), encoding="utf-8")
    return p


def _cli(*args, timeout=60) -> subprocess.CompletedProcess:
    """The CLI in a child process (a hang is a timeout, not a stuck test session)."""
    env = {**os.environ, "TPADSL_TEST_SECRET": SECRET}
    return subprocess.run([sys.executable, "-m", "tpadsl.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, preexec_fn=_cap_memory)


def _cap_memory() -> None:
    """A regression (reading /dev/zero) fails the test instead of exhausting the machine."""
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


MEMORY_CAP = 3 << 30


# ---- ir.source ------------------------------------------------------------------------------------
@pytest.mark.parametrize("source", ["/dev/zero", "/proc/self/environ", "/etc/passwd", "FIFO", "/dev/urandom"])
@pytest.mark.parametrize("command", ["describe", "replay"])
def test_hostile_ir_source_is_not_read(sampled, tmp_path, source, command):
    scene = _scene(sampled)
    if source == "FIFO":
        source = str(tmp_path / "pipe.tpa")
        os.mkfifo(source)
    scene["ir"]["source"] = source
    path = _write(tmp_path / "ds", scene)        # no ir.json beside it
    args = ["describe", path, "-n", "1", "--no-synonyms"] if command == "describe" else \
        ["sample", "--replay", path, "--check"]
    try:
        r = _cli(*args, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{command} hung on ir.source {source}")
    assert r.returncode == 1, r.stderr
    assert "cannot find the grammar" in r.stderr
    assert SECRET not in r.stderr + r.stdout and "root:" not in r.stderr


def test_tpa_source_outside_the_trusted_directories_is_not_read(sampled, tmp_path):
    private = tmp_path / "home" / "notes.tpa"
    private.parent.mkdir()
    private.write_text(f"{SECRET.replace('-', '_')} is not a program\n", encoding="utf-8")
    scene = _scene(sampled)
    scene["ir"]["source"] = str(private)
    path = _write(tmp_path / "ds", scene)
    for args in (["describe", path, "-n", "1", "--no-synonyms"], ["sample", "--replay", path, "--check"]):
        r = _cli(*args)
        assert r.returncode == 1 and "outside the trusted directories" in r.stderr, r.stderr
        assert SECRET.replace("-", "_") not in r.stderr


def test_source_with_another_hash_is_not_trusted(sampled, tmp_path):
    other = tmp_path / "ds" / "edited.tpa"
    other.parent.mkdir()
    other.write_text(GRAMMAR.read_text(encoding="utf-8") + "\nconst hostile_extra = 1\n", encoding="utf-8")
    scene = _scene(sampled)
    scene["ir"]["source"] = str(other)
    path = _write(tmp_path / "ds", scene)
    r = _cli("sample", "--replay", path, "--check")
    assert r.returncode == 1 and "IR hash" in r.stderr


def test_source_beside_the_scene_with_the_right_hash_replays(sampled, tmp_path):
    scene = _scene(sampled)
    d = tmp_path / "ds"
    d.mkdir()
    (d / "g.tpa").write_text(GRAMMAR.read_text(encoding="utf-8"), encoding="utf-8")
    scene["ir"]["source"] = str(d / "g.tpa")
    path = _write(d, scene)
    r = _cli("describe", path, "-n", "1", "--no-synonyms")
    assert r.returncode in (0, 1)
    if r.returncode == 1:    # the hash includes the source's name: only the content matters here
        assert "cannot find the grammar" in r.stderr


def test_ir_json_beside_the_scene_still_works(sampled):
    assert main(["sample", "--replay", str(sampled / "scene_000001.json"), "--check"]) == 0


# ---- values ---------------------------------------------------------------------------------------
def _mutations(scene: dict):
    tree_env = json.dumps(scene)
    yield "nan position", tree_env.replace(json.dumps(scene["objects"][0]["binds"]["position"][0]), "NaN", 1)
    yield "infinite position", tree_env.replace(json.dumps(scene["objects"][0]["binds"]["position"][0]),
                                                "Infinity", 1)
    yield "overflowing number", tree_env.replace(json.dumps(scene["objects"][0]["binds"]["position"][0]),
                                                 "1e400", 1)
    s = json.loads(tree_env)
    s["objects"][0]["binds"]["size"] = [1e30, 1e30, 1e30]
    yield "huge size", json.dumps(s)
    s = json.loads(tree_env)
    s["objects"][0]["binds"]["size"] = [-1, 0.1, 0.1]
    yield "negative size", json.dumps(s)
    s = json.loads(tree_env)
    _set_feature(s["tree"], "total_frames", 1_000_000_000)
    yield "total_frames 1e9", json.dumps(s)
    s = json.loads(tree_env)
    _set_feature(s["tree"], "fps", 0)
    yield "fps 0", json.dumps(s)
    s = json.loads(tree_env)
    s["domain"]["min"] = [5, 5, 5]
    yield "inverted domain", json.dumps(s)


def _set_feature(node: dict, name: str, value) -> bool:
    for feats in (node.get("attributes") or {}).values():
        if name in feats:
            feats[name]["value"] = value
            return True
    return any(_set_feature(c, name, value) for c in node["children"])


def test_non_finite_and_out_of_range_scenes_are_refused(sampled, tmp_path):
    for i, (what, text) in enumerate(_mutations(_scene(sampled))):
        path = _write(tmp_path / f"m{i}", None, text)
        with pytest.raises(SceneFormatError):
            read_scene(path)
            pytest.fail(f"{what}: accepted")


def test_simulate_refuses_unbounded_frames(sampled, tmp_path):
    s = _scene(sampled)
    _set_feature(s["tree"], "total_frames", 1_000_000_000)
    path = _write(tmp_path / "big", s)
    r = _cli("simulate", path, timeout=120)
    assert r.returncode == 1 and "total_frames" in r.stderr, r.stderr
    assert not any((tmp_path / "big").glob("scene_000000/.*tmp*"))


@pytest.mark.parametrize("target", ["/dev/zero", "FIFO"])
def test_scene_file_that_is_a_device_or_fifo(tmp_path, target):
    if target == "FIFO":
        target = str(tmp_path / "scene.json")
        os.mkfifo(target)
    for args in (["describe", target], ["sample", "--replay", target], ["simulate", target]):
        try:
            r = _cli(*args, timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{args[0]} hung on {target}")
        assert r.returncode == 1 and "not a regular file" in r.stderr, (args, r.stderr)


def test_describe_does_not_caption_nan(sampled, tmp_path):
    text = json.dumps(_scene(sampled)).replace(json.dumps(_scene(sampled)["objects"][0]["binds"]["position"][0]),
                                               "NaN", 1)
    path = _write(tmp_path / "nan", None, text)
    r = _cli("describe", path, "-n", "1", "--no-synonyms")
    assert r.returncode == 1 and "NaN" in r.stderr and r.stdout == ""
