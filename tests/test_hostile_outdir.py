"""Output directories that cannot be corrupted (issue 16, items 2, 3, 5, 6): a lock per directory,
no mixing of seeds or grammars, a manifest that says what is there, resume, files that honour the
umask, temporaries of killed runs removed, streaming indices (memory independent of -n), a scene
that cannot be written recorded as a per-scene failure."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tpadsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = ROOT / "grammar" / "tpa_net.tpa"
MEMORY_CAP = 3 << 30


def _cap_memory() -> None:
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def _start(*args, umask=None) -> subprocess.Popen:
    def pre():
        _cap_memory()
        if umask is not None:
            os.umask(umask)
    return subprocess.Popen([sys.executable, "-m", "tpadsl.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=pre)


def _run(*args, umask=None, timeout=300) -> subprocess.CompletedProcess:
    p = _start(*args, umask=umask)
    out, err = p.communicate(timeout=timeout)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def _scenes(d: Path) -> list[Path]:
    return sorted(d.glob("scene_*.json"))


def _wait_for_files(d: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> float:
    t0 = time.monotonic()
    while len(list(d.glob("scene_*.json"))) < n:
        if proc.poll() is not None:
            pytest.fail(f"the run ended early ({proc.returncode}): {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            pytest.fail(f"fewer than {n} scene files after {timeout} s")
        time.sleep(0.02)
    return time.monotonic() - t0


def _rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def _manifest(d: Path) -> dict:
    return json.loads((d / "manifest.json").read_text(encoding="utf-8"))


# ---- a billion scenes: streaming, lock, kill -9, resume --------------------------------------------
def test_billion_scenes_stream_lock_and_resume_after_kill(tmp_path):
    d = tmp_path / "D"
    a = _start("sample", GRAMMAR, "-n", 1_000_000_000, "--seed", 0, "-o", d, "-q")
    try:
        first = _wait_for_files(d, 1, a)
        rss_early = _rss_kib(a.pid)
        _wait_for_files(d, 300, a)
        rss_late = _rss_kib(a.pid)
        print(f"first scene file after {first:.2f} s; RSS {rss_early} KiB after 1 scene, {rss_late} KiB after 300")
        assert rss_late - rss_early < 50_000, (rss_early, rss_late)   # flat: no per-index memory

        # A second run into the same directory is refused, naming the holder.
        for seed in (0, 1):
            r = _run("sample", GRAMMAR, "-n", 5, "--seed", seed, "-o", d, "-q")
            assert r.returncode == 1 and f"pid {a.pid}" in r.stderr, r.stderr
        man = _manifest(d)
        assert man["status"] == "incomplete" and man["seed"] == 0
    finally:
        a.send_signal(signal.SIGKILL)
        a.wait()
    n_before = len(_scenes(d))
    assert n_before >= 300

    # The lock died with its holder; the same command resumes (skips what is there).
    r = _run("sample", GRAMMAR, "-n", n_before + 10, "--seed", 0, "-o", d, "-q")
    assert r.returncode == 0, r.stderr
    man = _manifest(d)
    assert man["status"] == "complete" and man["skipped"] >= n_before - 1 and man["written"] <= 11
    assert man["complete_ranges"] == [[0, n_before + 10]]
    assert len(_scenes(d)) == n_before + 10
    assert not [p for p in d.iterdir() if p.name.endswith(".tmp")]
    assert not (d / ".tpadsl.lock").exists()


def test_another_seed_or_grammar_is_refused_unless_overwrite(tmp_path):
    d = tmp_path / "D"
    assert main(["sample", str(GRAMMAR), "-n", "6", "--seed", "0", "-o", str(d), "-q"]) == 0
    before = {p.name: p.read_bytes() for p in _scenes(d)}
    assert main(["sample", str(GRAMMAR), "-n", "6", "--seed", "1", "-o", str(d), "-q"]) == 1
    other = ROOT / "tests" / "golden" / "recursive.tpa"
    assert main(["sample", str(other), "-n", "6", "--seed", "0", "-o", str(d), "-q"]) == 1
    assert {p.name: p.read_bytes() for p in _scenes(d)} == before          # nothing touched
    assert _manifest(d)["seed"] == 0

    assert main(["sample", str(GRAMMAR), "-n", "4", "--seed", "1", "-o", str(d), "-q", "--overwrite"]) == 0
    assert len(_scenes(d)) == 4
    assert {json.loads(p.read_text())["seed"] for p in _scenes(d)} == {1}
    assert _manifest(d)["seed"] == 1 and _manifest(d)["status"] == "complete"


def test_scene_files_without_a_manifest_are_recognised(tmp_path):
    d = tmp_path / "D"
    assert main(["sample", str(GRAMMAR), "-n", "3", "--seed", "0", "-o", str(d), "-q"]) == 0
    (d / "manifest.json").unlink()                 # as after a crash of an old version
    assert main(["sample", str(GRAMMAR), "-n", "3", "--seed", "5", "-o", str(d), "-q"]) == 1
    assert main(["sample", str(GRAMMAR), "-n", "3", "--seed", "0", "-o", str(d), "-q"]) == 0


def test_rerun_resumes_and_rewrites_only_what_is_missing(tmp_path):
    d = tmp_path / "D"
    assert main(["sample", str(GRAMMAR), "-n", "40", "-o", str(d), "-q"]) == 0
    ref = {p.name: p.read_bytes() for p in _scenes(d)}
    for p in _scenes(d)[::8]:
        p.unlink()
    mtimes = {p.name: p.stat().st_mtime_ns for p in _scenes(d)}
    assert main(["sample", str(GRAMMAR), "-n", "40", "-o", str(d), "-q"]) == 0
    assert {p.name: p.read_bytes() for p in _scenes(d)} == ref
    assert all(p.stat().st_mtime_ns == mtimes[p.name] for p in _scenes(d) if p.name in mtimes)
    man = _manifest(d)
    assert man["written"] == 5 and man["skipped"] == 35


@pytest.mark.parametrize("umask,mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_files_honour_the_umask(tmp_path, umask, mode):
    d = tmp_path / "D"
    r = _run("sample", GRAMMAR, "-n", 2, "-o", d, "-q", umask=umask)
    assert r.returncode == 0, r.stderr
    for p in [*_scenes(d), d / "manifest.json", d / "ir.json"]:
        assert p.stat().st_mode & 0o777 == mode, (p.name, oct(p.stat().st_mode))
    r = _run("compile", GRAMMAR, "-o", tmp_path / "ir.json", umask=umask)
    assert (tmp_path / "ir.json").stat().st_mode & 0o777 == mode


def test_temporaries_of_a_killed_run_are_removed(tmp_path):
    d = tmp_path / "D"
    assert main(["sample", str(GRAMMAR), "-n", "2", "-o", str(d), "-q"]) == 0
    dead = 2**22 + 12345                     # above the usual pid_max: no such process
    litter = d / f".scene_000007.json.{dead}.0badc0de.tmp"
    litter.write_text("{half a scene")
    assert main(["sample", str(GRAMMAR), "-n", "3", "-o", str(d), "-q"]) == 0
    assert not litter.exists()


# ---- environment errors -----------------------------------------------------------------------------
def test_output_path_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["sample", str(GRAMMAR), "-n", "2", "-o", str(f), "-q"]) == 1
    assert "not a directory" in capsys.readouterr().err
    assert main(["sample", str(GRAMMAR), "-n", "2", "-o", str(f / "sub"), "-q"]) == 1
    assert f.read_text() == "x"


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EACCES])
def test_disk_full_or_read_only_is_a_clear_error(tmp_path, capsys, monkeypatch, code):
    import tpadsl.files as files
    real = files.write_atomic
    calls = {"n": 0}

    def failing(path, data, **kw):
        calls["n"] += 1
        if calls["n"] > 4 and Path(path).name.startswith("scene_"):
            raise OSError(code, os.strerror(code), str(path))
        return real(path, data, **kw)

    monkeypatch.setattr(files, "write_atomic", failing)
    d = tmp_path / "D"
    assert main(["sample", str(GRAMMAR), "-n", "50", "-o", str(d), "-q"]) == 1
    err = capsys.readouterr().err
    assert os.strerror(code) in err and "internal error" not in err
    man = _manifest(d)
    assert man["status"] in ("incomplete", "interrupted") and man["complete_ranges"] == []


def test_a_scene_that_cannot_be_written_is_a_recorded_failure(tmp_path, capsys):
    text = GRAMMAR.read_text(encoding="utf-8").replace("cone([0, 1, 0], 20 deg)",
                                                       "cone([0, uniform(1, 2) * 1e308 * 10, 0], 20 deg)")
    g = tmp_path / "g.tpa"
    g.write_text(text, encoding="utf-8")
    d = tmp_path / "D"
    assert main(["sample", str(g), "-n", "30", "-o", str(d), "-q"]) == 1
    man = _manifest(d)
    assert man["failed"] and all("cannot be written" in f["error"] for f in man["failed"])
    assert man["written"] + len(man["failed"]) == 30 and len(_scenes(d)) == man["written"]
    assert "internal error" not in capsys.readouterr().err
