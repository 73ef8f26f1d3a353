"""``erosim wall`` (coupler.immersed_wall.at_rest): a coupled scene's plate held at rest for the
whole run, and the budget of its wall, with the real solvers on the small laminar scene."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import SCENES

from coupler.foam.times import time_directories
from coupler.immersed_wall.at_rest import wall_scene
from coupler.immersed_wall.budget import momentum_balance
from coupler.scene import SceneError, load_scene

pytestmark = pytest.mark.openfoam

SCENE = SCENES / "coupled_laminar_shear.toml"


def test_the_wall_scene_never_releases_the_plate_and_writes_as_asked():
    scene = load_scene(SCENE)
    held = wall_scene(scene, 30.0, 1.5)
    c = held["coupling"]
    step = min(scene["time"]["max_dt"], scene["time"]["max_courant"] * scene.cell_size / 1.3)
    # even at the largest step the spin-up outlasts the run
    assert c["spinup_windows"] * c["window_steps"] * scene["time"]["max_dt"] > 30.0
    assert c["checkpoint_every"] * c["window_steps"] * step == pytest.approx(1.5, rel=0.1)
    assert held["time"]["end_time"] == 30.0
    with pytest.raises(SceneError, match="write-every 40: expected 0 < write-every <= time"):
        wall_scene(scene, 30.0, 40.0)


def wall(case: Path, time: float, *extra: str) -> subprocess.CompletedProcess:
    out = subprocess.run([sys.executable, "-m", "coupler.cli", "wall", str(SCENE), "-o",
                          str(case), "--time", str(time), "--average-from", "10",
                          "--write-every", "0.5", "--np", "1", *extra],
                         check=False, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    return out


def test_erosim_wall_holds_the_plate_and_its_budget_closes(tmp_path):
    case = tmp_path / "wall"
    out = wall(case, 12)
    result = json.loads((case / "wall.json").read_text())
    assert "plate / top wall" in out.stdout
    # the plate never moved: every window of the history is a spin-up window, and the
    # surface never left its rest place
    with h5py.File(case / "history.h5") as h:
        coupled = h["windows/coupled"][()]
        moved = h["surface_displacement"][()]
        last = h["windows/time"][-1]
    assert coupled.size > 10 and not coupled.any()
    assert not np.any(moved)
    assert last == pytest.approx(12.0, abs=0.1)
    # written about every 0.5: the times after t = 10 are 4 or more
    times = [t for t, _ in time_directories(case) if t > 10.0 + 1e-9]
    assert result["snapshots"] == len(times) >= 4
    # laminar and steady by t = 10 (the start's error decays as e^(-t/2), e^-5 left): the
    # per-step ratio is the written times' balance, and the written
    # times' lower boundary / top is the last balance's (the plate and bottom wall over top)
    b = momentum_balance(case)
    lower = b.lower_stress / b.top_stress
    assert result["snapshot_lower_over_top"] == pytest.approx(lower, rel=1e-3)
    assert result["stress_ratio"]["ratio"] == pytest.approx(
        b.plate_stress / (b.top_stress + b.bottom_stress), rel=2e-3)
    # per step with the option's record of the bottom wall's drag: the lower boundary over
    # the top wall alone, the written times' again; one 15-T0 block, their mean
    assert result["lower_stress_ratio"]["ratio"] == pytest.approx(lower, rel=2e-3)
    blocks = result["lower_over_top_blocks"]
    assert blocks["starts"] == [10.0] and blocks["means"] == pytest.approx(
        [result["snapshot_lower_over_top"]], rel=1e-12)
    assert len(result["interior_u_per_layer_bottom_first"]) == round(0.25 * 32)
    assert np.isfinite(result["bottom_share"])
    # continued to a longer time from its checkpoints: the average grows, the plate still rests
    wall(case, 13.5, "--restart")
    longer = json.loads((case / "wall.json").read_text())
    assert longer["stress_ratio"]["window"][1] == pytest.approx(13.5, abs=0.05)
    assert longer["snapshots"] == len([t for t, _ in time_directories(case) if t > 10 + 1e-9])
    assert longer["snapshots"] >= result["snapshots"] + 2
    with h5py.File(case / "history.h5") as h:
        assert not h["windows/coupled"][()].any()
        assert h["windows/time"][-1] == pytest.approx(13.5, abs=0.1)
