"""Shared figure helpers: Agg figures saved small (the report keeps its PNGs under ~3 MB)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["DPI", "save"]

#: Resolution of the report's PNGs: readable at page width, 40-120 kB each.
DPI = 100


def save(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    """Lay out and write ``fig`` as PNG; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
