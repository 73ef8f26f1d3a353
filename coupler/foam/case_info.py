"""The erosim record of a case, ``erosim_case.json``: the scene it was written from (its
values and digest), the ranks, the mesh, the walls; and the scene read back from it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from coupler.scene import Scene

__all__ = ["CASE_INFO", "case_scene", "read_case_info"]

#: the record's file name in a case folder
CASE_INFO = "erosim_case.json"


def case_scene(case_dir: Path) -> Scene:
    """The validated scene a case was written from (as recorded in ``erosim_case.json``)."""
    from coupler.scene import scene_from_dict

    info = read_case_info(case_dir)
    source = Path(info["scene_file"]) if info.get("scene_file") else None
    return scene_from_dict(info["scene"], source=source, check_files=False)


def read_case_info(case_dir: Path) -> dict[str, Any]:
    """The erosim record of a case (``erosim_case.json``)."""
    path = Path(case_dir) / CASE_INFO
    if not path.is_file():
        raise FileNotFoundError(f"{case_dir} is not an erosim case: {CASE_INFO} is missing")
    return json.loads(path.read_text())
