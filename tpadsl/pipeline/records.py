"""Reading a dataset's records: the JSONL manifest and the check pass rates per model."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import TpaError
from .store import Dataset

MANIFEST = "manifest.jsonl"


class DatasetFormatError(TpaError):
    """A directory is not a dataset `tpadsl run` wrote (or its manifest is damaged)."""


def read_manifest(dataset) -> list[dict]:
    """The records of ``DATASET/manifest.jsonl``, in order."""
    m = Path(dataset) / MANIFEST
    if not m.is_file():
        raise DatasetFormatError(f"{dataset}: no {MANIFEST}; is this a `tpadsl run` dataset?")
    out = []
    for n, line in enumerate(m.read_text(encoding="utf-8").splitlines(), 1):
        if line.strip():
            try:
                out.append(json.loads(line))
            except ValueError as e:
                raise DatasetFormatError(f"{m}:{n}: not a JSON record ({e})") from None
    return out


def check_rates(ds: Dataset) -> dict:
    """Per dynamic model: attempts whose checks were evaluated, and how many passed them all."""
    c: dict = {}

    def add(model, ok):
        d = c.setdefault(model, {"passed": 0, "verified": 0})
        d["verified"] += 1
        d["passed"] += int(ok)

    for r in ds.records("scenes") + ds.records("rejected"):
        for a in r.get("rejected_attempts", r.get("attempts", [])):
            if a.get("stage") == "verify":
                add(a.get("model"), False)
        if r.get("status") != "rejected" and r.get("checks"):
            add(r["model"], all(x["passed"] for x in r["checks"]))
    for d in c.values():
        d["rate"] = d["passed"] / d["verified"] if d["verified"] else 0.0
    return dict(sorted(c.items()))
