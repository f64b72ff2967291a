"""``tpadsl gallery DATASET``: one static HTML page (``DATASET/gallery/index.html``) showing every
complete scene: its videos (every view), captions with their grounding spans highlighted, the
scene tree with labels, the check results, and the dataset's coverage plots. Paths are relative,
so the page works from the file system or any static web server; no script or network is used
except a small inline script that starts the videos."""

from __future__ import annotations

import html
import json
import os
from pathlib import Path

from .records import read_manifest

_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222}
.scene{border:1px solid #ccc;border-radius:6px;padding:1em;margin:1em 0}
.videos video{width:192px;height:192px;background:#000;margin-right:6px}
.cap{margin:.3em 0}.k-mention{border-bottom:2px solid #88a}.k-noun{background:#cde8ff}
.k-adjective{background:#ffe2b8}.k-verb{background:#d8f5c8;font-weight:600}.k-adverb{background:#f3d0f5}
.k-preposition,.k-complement,.k-relation{background:#eee5c8}
table.checks td,table.checks th{padding:2px 8px;font-size:90%}.pass{color:#176b1a}.fail{color:#a31515}
.tree{font-size:85%}.meta{color:#666;font-size:90%}img.cov{max-width:100%;border:1px solid #ddd}
"""


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def caption_html(cap: dict) -> str:
    """The caption's text with each grounding span wrapped in ``<span class="k-KIND">``."""
    text = cap["text"]
    spans = [s for s in cap.get("spans", []) if 0 <= s.get("start", -1) < s.get("end", -1) <= len(text)]
    bounds = sorted({0, len(text)} | {s["start"] for s in spans} | {s["end"] for s in spans})
    out = []
    for a, b in zip(bounds, bounds[1:]):
        cover = [s for s in spans if s["start"] <= a and b <= s["end"]]
        piece = _e(text[a:b])
        if not cover:
            out.append(piece)
            continue
        kinds = " ".join(sorted({f"k-{s['kind']}" for s in cover}))
        title = "; ".join(sorted({" ".join(str(s[k]) for k in ("kind", "object", "feature", "label", "dynamic")
                                           if s.get(k)) for s in cover}))
        out.append(f'<span class="{kinds}" title="{_e(title)}">{piece}</span>')
    return "".join(out)


def tree_html(node: dict) -> str:
    feats = []
    for attr, fs in (node.get("attributes") or {}).items():
        for name, v in fs.items():
            if isinstance(v, dict):
                feats.append(f"<li>{_e(attr)}.{_e(name)} = <b>{_e(v.get('label'))}</b></li>")
    kids = "".join(f"<li>{tree_html(c)}</li>" for c in node.get("children", ()))
    body = (f"<ul>{''.join(feats)}</ul>" if feats else "") + (f"<ul>{kids}</ul>" if kids else "")
    return f"<details><summary>{_e(node.get('id'))} ({_e(node.get('symbol'))})</summary>{body}</details>"


def checks_html(checks: list) -> str:
    if not checks:
        return "<p class='meta'>no checks evaluated</p>"
    rows = []
    for c in checks:
        ok = "pass" if c["passed"] else "fail"
        val = c.get("error") or f"{c.get('left')} {c.get('op')} {c.get('right')}"
        rows.append(f"<tr class='{ok}'><td>{_e(c['name'])}</td><td>{_e(c.get('object', ''))}</td>"
                    f"<td><code>{_e(c['text'])}</code></td><td>{_e(val)}</td><td>{ok}</td></tr>")
    return ("<table class='checks'><tr><th>check</th><th>object</th><th>declared</th><th>observed</th>"
            f"<th></th></tr>{''.join(rows)}</table>")


def scene_html(dataset: Path, page_dir: Path, rec: dict) -> str:
    rel = lambda p: _e(os.path.relpath(dataset / p, page_dir))       # noqa: E731
    vids = "".join(f'<video src="{rel(v)}" muted loop playsinline controls preload="auto"></video>'
                   for v in rec["paths"].get("videos", []))
    caps = json.loads((dataset / rec["paths"]["captions"]).read_text(encoding="utf-8"))["captions"]
    scene = json.loads((dataset / rec["paths"]["scene"]).read_text(encoding="utf-8"))
    capl = "".join(f"<p class='cap'>{caption_html(c)}</p>" for c in caps)
    roles = ", ".join(f"{k}={v}" for k, v in rec["roles"].items())
    return (f"<section class='scene' id='{_e(rec['name'])}'><h2>{_e(rec['name'])}: {_e(rec['model'])}"
            f" / {_e(rec['relation'])}</h2><p class='meta'>roles {_e(roles)}; simulated by {_e(rec['backend'])}; "
            f"sample seed {_e(rec['sample_seed'])} (attempt {_e(rec['attempt'])})</p>"
            f"<div class='videos'>{vids or '<p class=meta>not rendered</p>'}</div>{capl}"
            f"<h3>checks</h3>{checks_html(rec.get('checks', []))}<h3>scene tree</h3>"
            f"<div class='tree'>{tree_html(scene.get('tree') or {})}</div></section>")


def write_gallery(dataset, output=None) -> Path:
    """Write the page; returns its path."""
    dataset = Path(dataset).resolve()
    page = Path(output).resolve() if output else dataset / "gallery" / "index.html"
    page.parent.mkdir(parents=True, exist_ok=True)
    recs = read_manifest(dataset)
    cov = "".join(f'<img class="cov" alt="{n}" src="{_e(os.path.relpath(dataset / "coverage" / n, page.parent))}">'
                  for n in ("models.png", "checks.png", "labels.png") if (dataset / "coverage" / n).is_file())
    body = "".join(scene_html(dataset, page.parent, r) for r in recs)
    doc = (f"<!doctype html><html><head><meta charset='utf-8'><title>tpadsl gallery: {_e(dataset.name)}</title>"
           f"<style>{_CSS}</style></head><body><h1>{_e(dataset.name)}: {len(recs)} scenes</h1>"
           f"<h2>coverage</h2>{cov or '<p class=meta>no coverage plots</p>'}{body}"
           "<script>for(const v of document.querySelectorAll('video')){v.play().catch(()=>{});}</script>"
           "</body></html>\n")
    tmp = page.with_name(f".{page.name}.{os.getpid()}.tmp")
    tmp.write_text(doc, encoding="utf-8")
    os.replace(tmp, page)
    return page
