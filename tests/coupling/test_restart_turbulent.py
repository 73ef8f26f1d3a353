"""A turbulent coupled run continued from a checkpoint is the same run, bit for bit.

The reduced erosion scene (``channel_erosion_reduced.toml``: 50 x 25 x 45 cells at bulk Re 4500
from its shipped turbulent state, the thesis's plate of 100 800 particles) with 2 spin-up windows,
a 2-window load ramp and checkpoints every 4 windows: an uninterrupted run of 10 windows against
a run stopped after 6 and restarted from its checkpoint of window 4 for 6 more. Every window
after the restart (4..9, 6 windows, all coupled) must carry the uninterrupted run's forces,
times, loads, displacements and damage to the last bit, and both runs' checkpoints of window 8
the same solid state and coupler state: a turbulent flow amplifies any difference at the
restart (before erosim wrote its checkpoints with 17 digits the forces differed by 1e-10 after
one window on 1 rank; with the parallel fluid decomposed anew for the restart, by 0.5-1.5 % in
F_x and 2.5-5x in F_z over the six windows after it).
"""

from __future__ import annotations

import io

import h5py
import numpy as np
import pytest
from conftest import SCENES

from coupler.coupling import CoupledRun
from coupler.coupling.checkpoint import latest_checkpoint
from coupler.foam.case import write_case
from coupler.scene import load_scene

pytestmark = pytest.mark.openfoam

SCENE = SCENES / "channel_erosion_reduced.toml"
HISTORY = ("windows/force", "windows/time", "windows/duration", "windows/solid_load_n",
           "windows/residual", "surface_loads", "surface_displacement", "damage")


def _scene(scheme: str):
    scene = load_scene(SCENE)
    scene["coupling"].update(spinup_windows=2, load_ramp_windows=2, checkpoint_every=4,
                             scheme=scheme)
    return scene


@pytest.mark.parametrize(("scheme", "ranks"), [("serial-explicit", 1), ("parallel-explicit", 1),
                                               ("serial-explicit", 2), ("parallel-explicit", 2)])
def test_a_restarted_turbulent_run_is_the_uninterrupted_run(tmp_path, scheme, ranks):
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    for case in (straight, resumed):
        write_case(_scene(scheme), case, nranks=ranks)
    CoupledRun(straight, nranks=ranks, stream=None).run(max_windows=10)
    CoupledRun(resumed, nranks=ranks, stream=None).run(max_windows=6)
    assert latest_checkpoint(resumed) == 4
    said = io.StringIO()
    CoupledRun(resumed, nranks=ranks, stream=said, restart=True).run(max_windows=6)
    assert "restarting from the checkpoint of window 4" in said.getvalue()
    with h5py.File(straight / "history.h5") as h1, h5py.File(resumed / "history.h5") as h2:
        assert h2["windows/index"][:].tolist() == list(range(10))
        assert h1["windows/coupled"][4:].all()
        for name in HISTORY:
            np.testing.assert_array_equal(h2[name][:], h1[name][:], err_msg=name)
        assert h2["windows/force"][4:].any()
    # the checkpoints both runs wrote after the restart: the same solid and coupler state
    with h5py.File(straight / "checkpoints" / "solid_8.h5") as s1, \
            h5py.File(resumed / "checkpoints" / "solid_8.h5") as s2:
        for name in s1["state"]:
            np.testing.assert_array_equal(s2["state"][name][...], s1["state"][name][...],
                                          err_msg=name)
        assert s1.attrs["time"] == s2.attrs["time"] and s1.attrs["time"] > 0
    with np.load(straight / "checkpoints" / "coupler_8.npz") as c1, \
            np.load(resumed / "checkpoints" / "coupler_8.npz") as c2:
        assert sorted(c1.files) == sorted(c2.files)
        assert "checks_growth_energy" in c1.files
        for name in c1.files:
            np.testing.assert_array_equal(c2[name], c1[name], err_msg=name)
