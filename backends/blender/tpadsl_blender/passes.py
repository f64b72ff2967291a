"""Cycles' passes of one rendered image, read from its multilayer EXR and turned into the ground
truth the worker writes (depth, segmentation, normals, flow; units in :mod:`tpadsl_blender.worker`),
and the visible pixels of each object. Needs no bpy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .plan import vectors_from_blender

_BG_DEPTH = 1e9   # Blender writes ~1e10 on background


def read_exr(path: Path) -> dict[str, np.ndarray]:
    """Passes of a Blender multilayer EXR by name (``Depth``, ``Normal``, ``Vector``,
    ``Object Index``): arrays (H, W) or (H, W, C), top row first."""
    import OpenEXR

    out: dict[str, np.ndarray] = {}
    with OpenEXR.File(str(path), separate_channels=True) as f:
        for part in f.parts:
            for name, ch in part.channels.items():
                layer, _, rest = name.partition(".")
                pas, _, comp = rest.rpartition(".")
                out.setdefault(pas or layer, {})[comp] = np.asarray(ch.pixels, np.float32)
    merged = {}
    for pas, comps in out.items():
        keys = sorted(comps, key=lambda c: "XYZWRGBA".find(c) if len(c) == 1 else 99)
        merged[pas] = comps[keys[0]] if len(keys) == 1 else np.stack([comps[k] for k in keys], -1)
    return merged


def annotations(passes: dict[str, np.ndarray], view: dict[str, Any], data: list[str], *,
                first: bool = False, last: bool = False) -> dict:
    """Ground-truth arrays from Cycles' passes and the flow AOVs (see the module docstring
    for units); ``first`` / ``last``: the first / last rendered frame (no backward /
    forward flow)."""
    intr = view["intrinsics"]
    out = {}
    missed = passes["Depth"] >= _BG_DEPTH if "Depth" in passes else None
    if "depth" in data:
        z = passes["Depth"]
        h, w = z.shape
        u = (np.arange(w) + 0.5 - intr["cx"]) / intr["fl_x"]
        v = (np.arange(h) + 0.5 - intr["cy"]) / intr["fl_y"]
        ray = np.sqrt(1 + u[None, :] ** 2 + v[:, None] ** 2)
        d = (z * ray).astype(np.float32)
        d[z >= _BG_DEPTH] = np.inf
        out["depth"] = d
    if "segmentation" in data:
        out["segmentation"] = np.rint(passes["Object Index"]).astype(np.uint16)
    if "normal" in data:
        n = vectors_from_blender(passes["Normal"][..., :3])
        norm = np.linalg.norm(n, axis=-1, keepdims=True)
        n = np.where(norm > 1e-6, n / np.maximum(norm, 1e-6), 0)
        if missed is not None:       # the same first-sample background as depth and ids
            n[missed] = 0.0
        out["normal"] = n.astype(np.float32)
    if "flow" in data:
        from .flow import AOV_COVER, AOV_NEXT, AOV_PREV, flow_from_aov

        c2w = np.asarray(view["c2w"])
        cover = passes[AOV_COVER]
        cover = cover if cover.ndim == 2 else cover[..., 0]
        for key, aov, none in (("flow_forward", AOV_NEXT, last),
                               ("flow_backward", AOV_PREV, first)):
            out[key] = np.zeros(cover.shape + (2,), np.float32) if none else \
                flow_from_aov(passes[aov][..., :3], cover, c2w, intr)
    return out


def instance_stats(seg: np.ndarray, names: dict[int, str]) -> dict[str, dict[str, Any]]:
    """Visible pixel count and 2D box ``[u0, v0, u1, v1]`` [px, pixel edges] per object."""
    out = {}
    for sid, name in names.items():
        ys, xs = np.nonzero(seg == sid)
        out[name] = {"id": sid, "pixels": int(len(xs)),
                     "bbox": [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]
                     if len(xs) else None}
    return out
