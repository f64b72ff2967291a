"""Errors of the asset pipeline: every one names the file or shape it is about."""

from __future__ import annotations

from ..errors import TpaError


class AssetError(TpaError):
    """A shape, mesh or prepared artefact cannot be produced."""


class UnknownShapeError(AssetError):
    """A shape id names no primitive, generated shape, library mesh or Thingi10K file."""


class MeshPathError(AssetError):
    """A mesh path lies outside the declared mesh roots, or does not exist."""


class MeshLoadError(AssetError):
    """A mesh file cannot be read (bad format, corrupt, unsupported extension)."""


class MeshDegenerateError(AssetError):
    """A mesh is empty, flat, has no area or no enclosed volume."""


class AssetToolError(AssetError):
    """A geometry tool (fTetWild, Warp) is missing or failed on an input."""
