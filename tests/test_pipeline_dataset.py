"""A small dataset made end to end (sample, simulate, verify, caption, render, write): its manifest
loads with Hugging Face `datasets`, its WebDataset shards read back with `webdataset`, its
coverage report and gallery are there, and the gallery plays in headless Chromium."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from pipeline_util import assert_no_partial, manifest, run, scene_dirs

N = 2


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipeline") / "ds"
    res = run(out, N, "--set", "verify.enforce=false")       # checks recorded, never rejected: a fixed cost
    assert res.returncode == 0, res.stderr
    assert "scenes complete" in res.stderr and "stage" in res.stderr        # the summary table
    return out


def test_the_dataset_has_n_complete_scenes_with_videos_captions_and_checks(dataset):
    assert scene_dirs(dataset) == [f"scene_{i:06d}" for i in range(N)]
    assert_no_partial(dataset)
    recs = manifest(dataset)
    assert [r["index"] for r in recs] == list(range(N))
    for r in recs:
        assert r["paths"]["videos"], r["name"]
        for v in r["paths"]["videos"]:
            assert (dataset / v).stat().st_size > 0
        assert r["captions"] and all(c["text"] and c["spans"] for c in r["captions"])
        assert r["checks"] and {"name", "text", "passed"} <= set(r["checks"][0])
        assert any("Physics.material" in f for f in r["labels"].values())      # labels of the tree
    log = (dataset / "run.log").read_text()
    assert "tpadsl run:" in log and "gallery:" in log


def test_the_manifest_loads_with_hugging_face_datasets(dataset, tmp_path):
    datasets = pytest.importorskip("datasets")
    ds = datasets.load_dataset("json", data_files=str(dataset / "manifest.jsonl"), split="train",
                               cache_dir=str(tmp_path / "hf"))
    assert len(ds) == N
    assert {"index", "paths", "captions", "labels", "model", "sample_seed", "checks"} <= set(ds.column_names)
    row = ds[0]
    want = manifest(dataset)[0]
    assert row["model"] == want["model"] and row["captions"][0]["text"] == want["captions"][0]["text"]
    assert row["captions"][0]["spans"][0]["start"] == want["captions"][0]["spans"][0]["start"]
    assert [c["name"] for c in row["checks"]] == [c["name"] for c in want["checks"]]


def test_webdataset_shards_read_back(dataset, tmp_path):
    wds = pytest.importorskip("webdataset")
    from tpadsl.cli import main
    assert main(["export", str(dataset), "--webdataset", "-o", str(tmp_path / "a"), "--shard-size", "1"]) == 0
    shards = sorted((tmp_path / "a").glob("shard-*.tar"))
    assert [s.name for s in shards] == [f"shard-{i:06d}.tar" for i in range(N)]
    samples = list(wds.WebDataset([str(s) for s in shards], shardshuffle=False, empty_check=False))
    want = manifest(dataset)
    assert [s["__key__"] for s in samples] == [r["name"] for r in want]
    for s, r in zip(samples, want):
        assert json.loads(s["json"]) == r
        assert json.loads(s["scene.json"])["index"] == r["index"]
        assert json.loads(s["captions.json"])["captions"][0]["text"] == r["captions"][0]["text"]
        assert s["view_00.mp4"] == (dataset / r["paths"]["videos"][0]).read_bytes()
    assert main(["export", str(dataset), "--webdataset", "-o", str(tmp_path / "b"), "--shard-size", "1"]) == 0
    assert all(a.read_bytes() == (tmp_path / "b" / a.name).read_bytes() for a in shards)    # deterministic


def test_the_coverage_report_compares_with_the_grammar(dataset):
    rep = json.loads((dataset / "coverage" / "coverage.json").read_text())
    obs, want = rep["observed"], rep["intended"]
    assert obs["scenes"] == N and sum(obs["models"].values()) == N
    assert abs(sum(want["models"].values()) - 1) < 1e-9 and set(want["models"]) >= set(obs["models"])
    assert abs(sum(want["labels"]["Physics.material"].values()) - 1) < 1e-9
    assert sum(obs["labels"]["Physics.material"].values()) >= N
    for m, checks in obs["checks"].items():
        assert all(c["evaluated"] >= c["passed"] for c in checks.values())
    for png in ("models.png", "labels.png", "checks.png"):
        assert (dataset / "coverage" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  "--autoplay-policy=no-user-gesture-required", "--virtual-time-budget=8000", "--dump-dom"]
PROBE = ("<script>const v=document.querySelector('video');"
         "v.addEventListener('timeupdate',()=>{if(v.currentTime>0)document.title='playing '+v.currentTime;});"
         "v.addEventListener('error',()=>{document.title='video error '+(v.error&&v.error.code);});</script>")


def test_the_gallery_loads_shows_n_scenes_and_a_video_plays_in_headless_chromium(dataset, tmp_path):
    browser = shutil.which("chromium")
    if browser is None:
        pytest.skip("Debian's chromium is not installed (scripts/setup.d/40-pipeline.sh installs it)")
    page = dataset / "gallery" / "index.html"
    text = page.read_text()
    assert text.count("<section class='scene'") == N
    probe = page.with_name("probe.html")          # the gallery as written, plus a playback probe
    probe.write_text(text.replace("</body>", PROBE + "</body>"))
    res = subprocess.run([browser, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", probe.as_uri()],
                         capture_output=True, text=True, timeout=120)
    dom = res.stdout
    assert dom.count('class="scene"') == N, res.stderr[-2000:]
    assert dom.count("<video") >= N
    assert "<title>playing " in dom, dom[:300]
    assert "k-verb" in dom and "checks" in dom and "<details>" in dom
