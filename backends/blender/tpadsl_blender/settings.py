"""Render settings of the worker's Blender scene: resolution, engine, samples, device (GPU where
one is usable), colour management and the passes and AOVs each image writes."""

from __future__ import annotations

from typing import Any


def _use_gpu(bpy, device: str) -> bool:
    if not device.startswith("cuda"):
        return False
    try:
        prefs = bpy.context.preferences.addons["cycles"].preferences
        for kind in ("OPTIX", "CUDA"):
            try:
                prefs.compute_device_type = kind
            except TypeError:
                continue
            prefs.get_devices()
            gpus = [d for d in prefs.devices if d.type == kind]
            if gpus:
                index = int(device.partition(":")[2] or -1)
                for i, d in enumerate(gpus):
                    d.use = index < 0 or i == index
                return True
    except Exception:  # noqa: BLE001 - no usable GPU: fall back to the CPU
        return False
    return False


def configure(bpy, job: dict[str, Any]) -> dict[str, Any]:
    scene = bpy.context.scene
    w, h = job["resolution"]
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.film_transparent = False
    r.use_motion_blur = False
    if job["threads"]:
        r.threads_mode, r.threads = "FIXED", job["threads"]
    scene.frame_start, scene.frame_end = 0, max(job["frames"])
    scene.view_settings.view_transform = "AgX"
    c = scene.cycles
    c.device = "GPU" if _use_gpu(bpy, job["device"]) else "CPU"
    c.samples = job["samples"]
    c.use_adaptive_sampling = True
    c.adaptive_threshold = 0.05
    c.adaptive_min_samples = 2
    # water needs in + out of every sheet it overlaps (thin sheets went black at 4 bounces)
    c.max_bounces, c.diffuse_bounces, c.glossy_bounces = 8, 1, 2
    c.transmission_bounces, c.transparent_max_bounces, c.volume_bounces = 8, 8, 0
    c.caustics_reflective = c.caustics_refractive = False
    c.sample_clamp_indirect = 2.0     # no fireflies from glass and water at a few samples
    c.use_denoising = job["denoise"]
    c.denoiser = "OPENIMAGEDENOISE"
    c.denoising_input_passes = "RGB_ALBEDO_NORMAL"
    c.denoising_prefilter = "FAST"
    c.seed = job.get("seed", 0)
    r.use_persistent_data = True
    vl = scene.view_layers[0]
    data = [p for p in job["passes"] if p != "rgb"]
    vl.use_pass_z = "depth" in data or "normal" in data    # normals: zero where nothing is hit
    vl.use_pass_normal = "normal" in data
    vl.use_pass_vector = False
    vl.use_pass_object_index = "segmentation" in data
    if "flow" in data:
        from .flow import AOV_COVER, AOV_NEXT, AOV_PREV

        for name, kind in ((AOV_NEXT, "COLOR"), (AOV_PREV, "COLOR"), (AOV_COVER, "VALUE")):
            aov = vl.aovs.add()
            aov.name, aov.type = name, kind
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "MATERIAL"
    return {"cycles_device": c.device, "data_passes": data}


def _set_engine(bpy, engine: str, job: dict[str, Any], *, data_only: bool = False) -> None:
    scene = bpy.context.scene
    if engine == "cycles":
        scene.render.engine = "CYCLES"
        scene.cycles.samples = 1 if data_only else job["samples"]
        scene.cycles.use_denoising = False if data_only else job["denoise"]
    elif engine == "workbench":
        scene.render.engine = "BLENDER_WORKBENCH"
    else:
        try:
            scene.render.engine = "BLENDER_EEVEE"
        except TypeError:
            scene.render.engine = "BLENDER_EEVEE_NEXT"
        if hasattr(scene, "eevee"):
            scene.eevee.taa_render_samples = job["samples"]
