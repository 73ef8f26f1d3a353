"""The error of the OpenFOAM side: an application failed, became unstable, or left no record."""

from __future__ import annotations

__all__ = ["FoamError"]


class FoamError(RuntimeError):
    """An OpenFOAM application failed or became unstable, or a record it writes is missing."""
