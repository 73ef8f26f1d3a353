"""What the tests share: where the project's files are, and the shipped scenes as dicts.

The folders under tests/ mirror the project's rooms (coupler's packages, peridynamics/,
openfoam_case/, workflows/); the tests of a top-level module (scene.py, scaling.py, ...) and of
the repository's rules sit here. Test modules import the names below (``from conftest import
SCENES, shipped_raw``; pytest puts this folder on the import path) or take the fixtures.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

#: the repository's root
ROOT = Path(__file__).resolve().parents[1]
#: the shipped scenes
SCENES = ROOT / "workflows" / "scenes"
#: data the tests compare with (reference histories)
DATA = Path(__file__).resolve().parent / "data"


def shipped_raw(name: str, **sections: dict) -> dict:
    """The shipped scene ``name`` (a file in workflows/scenes/) as its TOML dict, with each
    section of ``sections`` merged key by key over it (a new section is added)."""
    raw = tomllib.loads((SCENES / name).read_text())
    for section, values in sections.items():
        raw.setdefault(section, {}).update(values)
    return raw


def in_3d(raw: dict, width: float, cells: int) -> dict:
    """A plane-strain scene dict made 3D: ``cells`` fluid cells across a span of ``width``, and
    the solid 3D (in place; returned)."""
    raw["domain"].update(ly=width, ny=cells)
    raw["solid"]["dimension"] = "3d"
    return raw


@pytest.fixture(scope="session")
def shipped():
    """:func:`shipped_raw`, for tests and fixtures that take it as a fixture."""
    return shipped_raw
