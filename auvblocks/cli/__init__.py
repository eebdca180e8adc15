"""The ``auvblocks`` command."""

from .main import main

__all__ = ["main"]
