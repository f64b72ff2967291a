"""`tpadsl run` is resumable and safe: kill -9 mid-run loses nothing finished and leaves no half
scene; a rerun ends with exactly N complete scenes; two runs on one dataset are refused; a rerun
with other settings is refused."""

from __future__ import annotations

import os
import signal
import subprocess
import time

from pipeline_util import assert_no_partial, manifest, run, run_args, scene_dirs

FAST = ["--set", "render.enabled=false", "--set", "verify.enabled=false"]


def test_kill9_mid_run_then_resume_gives_exactly_n_scenes(tmp_path):
    out = tmp_path / "ds"
    n = 3
    proc = subprocess.Popen(run_args(out, n, *FAST, "--workers", "2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 400
    try:
        while time.time() < deadline and proc.poll() is None:
            if (out / "scenes").is_dir() and scene_dirs(out):
                break
            time.sleep(0.05)
        assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read()}"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    done_before = scene_dirs(out)
    assert 1 <= len(done_before) < n
    assert_no_partial(out)
    time.sleep(0.5)          # the killed run's workers die with it (no scene appears after the kill)
    assert scene_dirs(out) == done_before

    again = run(out, n, *FAST)
    assert again.returncode == 0, again.stderr
    assert f"{len(done_before)} finished earlier, {n - len(done_before)} to make" in again.stderr
    assert scene_dirs(out) == [f"scene_{i:06d}" for i in range(n)]
    assert_no_partial(out)
    assert not (out / ".tmp").exists() or not any((out / ".tmp").iterdir())
    assert [r["index"] for r in manifest(out)] == list(range(n))

    third = run(out, n, *FAST)                     # nothing left to do
    assert third.returncode == 0 and "0 to make" in third.stderr


def test_a_second_run_on_a_locked_dataset_is_refused(tmp_path):
    from tpadsl.pipeline.store import Dataset
    out = tmp_path / "ds"
    with Dataset(out):
        res = run(out, 0)
    assert res.returncode == 1
    assert "in use by another tpadsl run" in res.stderr and f"pid {os.getpid()}" in res.stderr


def test_a_rerun_with_other_settings_is_refused(tmp_path):
    out = tmp_path / "ds"
    assert run(out, 0).returncode == 0
    res = run(out, 0, "--seed", "5")
    assert res.returncode == 1 and "made with other settings" in res.stderr and "seed" in res.stderr
    assert run(out, 0, "--workers", "2").returncode == 0      # how scenes are made is not identity


def test_bad_config_is_a_clear_error(tmp_path):
    cfg = tmp_path / "run.yaml"
    cfg.write_text("frames: 10\nrender: {sampels: 3}\n")
    res = run(tmp_path / "ds", 1, "--config", str(cfg))
    assert res.returncode == 1 and "unknown setting 'sampels'" in res.stderr
    res = run(tmp_path / "ds", 1, "--set", "frames=many")
    assert res.returncode == 1 and "frames must be a whole number" in res.stderr
    assert not (tmp_path / "ds").exists()
