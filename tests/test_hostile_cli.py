"""Exit codes that mean what the README says and bounded work (issue 16, item 7 and the low ones):
caps on options (bad usage, exit 2), environment and user errors (exit 1, a clear message, never
"internal error"), parsing that stops early on absurd nesting, workers that end with their parent
and print nothing, ``simulate`` temporaries cleaned."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tpadsl.cli import main
from tpadsl.errors import TpaError

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = ROOT / "grammar" / "tpa_net.tpa"
MEMORY_CAP = 3 << 30


def _cap_memory() -> None:
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def _cli(*args, timeout=300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tpadsl.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=_cap_memory, **kw)


@pytest.fixture(scope="module")
def scenes(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("scenes")
    assert main(["sample", str(GRAMMAR), "-n", "20", "-o", str(d), "-q"]) == 0
    return d


def _mpm_scene(scenes: Path) -> Path:
    return next(p for p in sorted(scenes.glob("scene_*.json")) if '"simulator":"mpm"' in p.read_text())


# ---- caps: bad usage -------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [
    ["sample", "-n", "4", "--workers", "1000"],
    ["sample", "-n", "4", "--workers", "0"],
    ["sample", "-n", "4", "--max-attempts", "0"],
    ["sample", "-n", "4", "--max-attempts", "-5"],
    ["sample", "-n", "4", "--max-attempts", "10000000"],
    ["render", "SCENES", "--resolution", "100000"],
    ["render", "SCENES", "--resolution", "0"],
    ["render", "SCENES", "--frames", "0:1:0"],
    ["render", "SCENES", "--frames", "5:2"],
    ["render", "SCENES", "--frames=-3:2"],
    ["render", "SCENES", "--views", "100000"],
])
def test_options_beyond_their_caps_are_bad_usage(scenes, capsys, args):
    args = [str(scenes) if a == "SCENES" else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "must" in err and "internal error" not in err


def test_max_attempts_is_what_was_asked(scenes, tmp_path):
    assert main(["sample", str(GRAMMAR), "-n", "3", "--max-attempts", "1", "-o", str(tmp_path / "D"), "-q"]) in (0, 1)
    for p in (tmp_path / "D").glob("scene_*.json"):
        assert json.loads(p.read_text())["attempts"] == 1


# ---- environment and user errors: exit 1 -----------------------------------------------------------
def test_duration_inf_is_a_clear_error(scenes):
    pytest.importorskip("tpadsl_warp_mpm")
    for value in ("inf", "nan", "-1", "1e9"):
        r = _cli("simulate", _mpm_scene(scenes), "--duration", value)
        assert r.returncode == 1 and "--duration must be" in r.stderr, r.stderr
        assert "internal error" not in r.stderr


def test_a_device_that_is_not_there(scenes):
    pytest.importorskip("tpadsl_warp_mpm")
    r = _cli("simulate", _mpm_scene(scenes), "--device", "cuda:7", "--duration", "0.05", "--set", "resolution=16")
    if r.returncode == 0:
        pytest.skip("this machine has a cuda:7")
    assert r.returncode == 1 and "cuda:7" in r.stderr and "internal error" not in r.stderr, r.stderr


def test_invalid_utf8_in_a_scene_file_has_a_position(tmp_path, capsys):
    p = tmp_path / "scene_000000.json"
    p.write_bytes(b'{"format": "tpadsl.scene",\n "x": "\xc3\x28"}\n')
    assert main(["describe", str(p)]) == 1
    assert f"{p}:2:8: invalid UTF-8" in capsys.readouterr().err


def test_stdout_closed_early_is_not_an_error():
    p = subprocess.Popen([sys.executable, "-m", "tpadsl.cli", "sample", str(GRAMMAR), "-n", "500"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_cap_memory)
    p.stdout.read(1000)
    p.stdout.close()                                   # as `| head -c 1000` does
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 0, err
    assert "Traceback" not in err and "internal error" not in err


# ---- parsing: bounded work -------------------------------------------------------------------------
def _tree_count(text: str) -> tuple[int, TpaError | None]:
    """How many parse-tree nodes the parser builds for ``text`` (the work it does)."""
    from lark import tree as lark_tree
    from tpadsl.parser import parse
    n = {"trees": 0}
    real = lark_tree.Tree.__init__

    def counting(self, *a, **k):
        n["trees"] += 1
        real(self, *a, **k)

    lark_tree.Tree.__init__ = counting
    try:
        parse(text, filename="deep.tpa")
        err = None
    except TpaError as e:
        err = e
    finally:
        lark_tree.Tree.__init__ = real
    return n["trees"], err


@pytest.mark.parametrize("text", [
    "const x = " + "+".join(["1"] * 500_000) + "\n",                 # 500k terms, 1 MB
    "const x = " + "(" * 100_000 + "1" + ")" * 100_000 + "\n",        # 200k characters nested
    "const x = " + "abs(" * 50_000 + "1" + ")" * 50_000 + "\n",
])
def test_absurd_nesting_stops_the_parser_early(text):
    trees, err = _tree_count(text)
    assert err is not None and "nested too deeply" in err.message
    assert trees < 5_000, f"{trees} parse-tree nodes built before refusing"


# ---- workers and temporaries ------------------------------------------------------------------------
def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def test_orphaned_workers_end_quietly(tmp_path):
    d = tmp_path / "D"
    p = subprocess.Popen([sys.executable, "-m", "tpadsl.cli", "sample", str(GRAMMAR), "-n", "1000000000",
                          "--workers", "2", "-o", str(d), "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         preexec_fn=_cap_memory)
    t0 = time.monotonic()
    while len(list(d.glob("scene_*.json"))) < 200:
        assert p.poll() is None and time.monotonic() - t0 < 120
        time.sleep(0.05)
    kids = _children(p.pid)
    assert kids, "no worker processes"
    p.send_signal(signal.SIGKILL)
    p.wait()
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{k}").exists() and "Z" not in Path(f"/proc/{k}/stat").read_text().split()[2]
              for k in kids if Path(f"/proc/{k}").exists()):
        assert time.monotonic() < deadline, "workers outlived their parent"
        time.sleep(0.1)
    err = p.stderr.read().decode()
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_simulate_removes_temporaries_of_a_killed_run(scenes):
    pytest.importorskip("tpadsl_warp_mpm")
    scene = _mpm_scene(scenes)
    out = scene.parent / scene.stem
    out.mkdir(exist_ok=True)
    dead = 2**22 + 4321
    litter = out / f".sim.tmp-{dead}-0123456789ab"
    (litter / "frames").mkdir(parents=True)
    (litter / "frames" / "f0.npz").write_bytes(b"x" * 1000)
    r = _cli("simulate", scene, "--duration", "0.05", "--set", "resolution=16", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert not litter.exists()
    assert (out / "sim").is_dir()
