"""``[plate] base``: the bottom wall's condition under the plate is in the case's velocity
fields, so a changed base rewrites ``0/U`` of a case not yet run and is refused for one that
has written times (they would keep the old wall)."""

from __future__ import annotations

import pytest

from coupler.foam.case import write_case
from coupler.scene import SceneError, scene_from_dict


def scene(base: str):
    return scene_from_dict({"domain": {"lx": 0.25, "ly": 0.125, "lz": 1.125, "nx": 8, "ny": 4,
                                       "nz": 36},
                            "plate": {"enabled": True, "height": 0.125, "base": base}})


def bottom_wall(case) -> str:
    text = (case / "0" / "U").read_text()
    block = text[text.index("bottomWall"):]
    return block[block.index("type") + 4:block.index(";")].strip()


def test_a_changed_base_rewrites_the_bottom_wall_or_is_refused(tmp_path):
    case = tmp_path / "case"
    write_case(scene("no_slip"), case)
    assert bottom_wall(case) == "noSlip"
    changed = write_case(scene("slip"), case)
    assert bottom_wall(case) == "slip"
    assert any("bottomWall" in entry for entry in changed)
    assert not any("bottomWall" in e for e in write_case(scene("slip"), case))  # up to date
    (case / "1").mkdir()  # a written time: the run went on with the slip base
    with pytest.raises(SceneError, match=r"\[plate\] base = 'no_slip': .* was run with 'slip'"):
        write_case(scene("no_slip"), case)
