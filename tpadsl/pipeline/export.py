"""``tpadsl export --webdataset``: the complete scenes of a dataset as WebDataset tar shards.

Each sample is keyed by the scene's name; its members are ``NAME.json`` (the manifest record),
``NAME.scene.json``, ``NAME.captions.json`` and ``NAME.view_NN.mp4`` (one per rendered view).
Shards are ``shard-NNNNNN.tar`` with ``shard_size`` scenes each, written deterministically
(sorted members, zero mtimes and owners) and atomically.
"""

from __future__ import annotations

import io
import json
import os
import tarfile
from pathlib import Path

from ..errors import TpaError
from .records import read_manifest


class ExportError(TpaError):
    """A dataset cannot be exported."""


def _members(dataset: Path, rec: dict) -> list[tuple[str, bytes]]:
    name = rec["name"]
    out = [(f"{name}.json", (json.dumps(rec, sort_keys=True, ensure_ascii=False) + "\n").encode())]
    for ext, key in (("scene.json", "scene"), ("captions.json", "captions")):
        out.append((f"{name}.{ext}", (dataset / rec["paths"][key]).read_bytes()))
    for v in rec["paths"].get("videos", []):
        view = Path(v).parent.name                      # view_00
        out.append((f"{name}.{view}.mp4", (dataset / v).read_bytes()))
    return sorted(out)


def _add(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mtime, info.mode, info.uid, info.gid = len(data), 0, 0o644, 0, 0
    info.uname = info.gname = ""
    tar.addfile(info, io.BytesIO(data))


def export_webdataset(dataset, output=None, *, shard_size: int = 100) -> list[Path]:
    """Write the shards; returns their paths."""
    dataset = Path(dataset)
    if shard_size < 1:
        raise ExportError(f"--shard-size must be at least 1, got {shard_size}")
    recs = read_manifest(dataset)
    out = Path(output) if output else dataset / "webdataset"
    out.mkdir(parents=True, exist_ok=True)
    shards = []
    for k in range(0, len(recs), shard_size):
        path = out / f"shard-{k // shard_size:06d}.tar"
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with tarfile.open(tmp, "w", format=tarfile.USTAR_FORMAT) as tar:
            for rec in recs[k:k + shard_size]:
                try:
                    for name, data in _members(dataset, rec):
                        _add(tar, name, data)
                except OSError as e:
                    tmp.unlink(missing_ok=True)
                    raise ExportError(f"{dataset}: {rec['name']}: cannot read {e.filename}: {e.strerror}") from None
        os.replace(tmp, path)
        shards.append(path)
    return shards
