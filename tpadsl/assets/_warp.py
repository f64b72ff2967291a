"""Warp kernels for mesh queries on the CPU (or a GPU the caller names); imported lazily.

The kernel cache lives under ``tpadsl.paths.cache_dir('warp')`` unless Warp was initialised
before by someone else.
"""

from __future__ import annotations

import numpy as np

_wp = None
_kernels = None


def warp():
    """The ``warp`` module, initialised with tpadsl's kernel cache directory."""
    global _wp
    if _wp is None:
        try:
            import warp as wp
        except ImportError as exc:
            from .errors import AssetToolError
            raise AssetToolError("mesh queries need Warp: pip install warp-lang==1.19.0") from exc
        from ..paths import cache_dir
        if not _initialised(wp):
            wp.config.kernel_cache_dir = str(cache_dir("warp"))
            wp.config.quiet = True                              # warp < 1.10
            if hasattr(wp, "LOG_WARNING"):
                wp.config.log_level = wp.LOG_WARNING            # no banner, no per-module load lines
            wp.init()
        _wp = wp
    return _wp


def _initialised(wp) -> bool:
    try:  # warp >= 1.10 keeps its runtime in warp._src.context
        from warp._src import context
    except ImportError:  # pragma: no cover - older layouts
        context = getattr(wp, "context", None)
    return getattr(context, "runtime", None) is not None


def _build():
    wp = warp()

    @wp.kernel
    def assets_mesh_sdf_kernel(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), max_dist: float,
                               accuracy: float, out_sdf: wp.array(dtype=float)):
        """Signed distance [m] of each point to the mesh, negative inside (winding number >= 0.5)."""
        i = wp.tid()
        p = points[i]
        q = wp.mesh_query_point_sign_winding_number(mesh, p, max_dist, accuracy, 0.5)
        if q.result:
            c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
            out_sdf[i] = q.sign * wp.length(p - c)
        else:
            out_sdf[i] = max_dist

    return {"sdf": assets_mesh_sdf_kernel}


def signed_distance(vertices, faces, points, *, device: str = "cpu", accuracy: float = 2.0) -> np.ndarray:
    """Signed distance (float64, negative inside) from ``points`` (n, 3) to a triangle mesh.

    The sign is the generalised winding number (Barill et al. 2018, Warp's fast approximation with
    ``accuracy`` = beta), so it is meaningful for meshes with small holes or cracks.
    """
    global _kernels
    wp = warp()
    if _kernels is None:
        _kernels = _build()
    pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros(0)
    mesh = wp.Mesh(points=wp.array(np.asarray(vertices, dtype=np.float32), dtype=wp.vec3, device=device),
                   indices=wp.array(np.asarray(faces, dtype=np.int32).reshape(-1), dtype=wp.int32, device=device),
                   support_winding_number=True)
    ext = np.ptp(np.asarray(vertices), axis=0).max()
    span = np.ptp(np.concatenate([pts, np.asarray(vertices, dtype=np.float32)]), axis=0).max()
    max_dist = float(10.0 * (ext + span) + 1.0)
    wp_pts = wp.array(pts, dtype=wp.vec3, device=device)
    out = wp.zeros(len(pts), dtype=float, device=device)
    wp.launch(_kernels["sdf"], dim=len(pts), inputs=[mesh.id, wp_pts, max_dist, float(accuracy)],
              outputs=[out], device=device)
    return out.numpy().astype(np.float64)
