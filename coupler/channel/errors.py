"""The one error of the channel statistics: a case that cannot be averaged."""

from __future__ import annotations

__all__ = ["StatsError"]


class StatsError(ValueError):
    """The case cannot be averaged: missing metadata, no snapshots, bad field files."""
