"""The tool's version (one place; recorded in every IR and scene file)."""

__version__ = "0.1.0"
