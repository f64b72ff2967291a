"""tpadsl's Blender renderer backend (entry point ``blender`` in group ``tpadsl.backends``).

Importing this package imports neither bpy nor the renderer; see
:class:`tpadsl_blender.renderer.RendererBlender` and docs/render.md.
"""

__version__ = "0.1.0"
