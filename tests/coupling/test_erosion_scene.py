"""The reduced erosion scene (``workflows/scenes/channel_erosion_reduced.toml``, the demo's base):
what it is built of, and a few of its windows with the real solvers.

The scene is the one the erosion-onset study chose (docs/results.md, "The erosion-onset
study"): the thesis's material on the thesis's lattice (12 + 2 layers) under the 40-cell fluid,
4-step windows, the loads ramped over 115 windows, from the shipped flow over the plate at rest.
Its long runs are benchmarks; here only its set-up and its first windows.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from conftest import SCENES, shipped_raw

from coupler.coupling import CoupledRun
from coupler.coupling.plate import plate_from_scene
from coupler.foam.case import write_case
from coupler.foam.flow_state import load_state
from coupler.scene import scene_from_dict

SCENE = SCENES / "channel_erosion_reduced.toml"


def _raw() -> dict:
    return shipped_raw(SCENE.name)


def test_the_reduced_scene_has_the_thesis_material_on_the_thesis_lattice():
    scene = scene_from_dict(_raw(), source=SCENE)
    plate = plate_from_scene(scene)
    # 12 free + 2 anchored layers of h_p / 12 under 50 x 25 cells of 0.025: 120 x 60 x 14
    assert plate.body.shape == (120, 60, 14)
    assert plate.body.anchored.sum() == 120 * 60 * 2
    assert plate.lattice.spacing == pytest.approx(0.125 / 12, rel=1e-12)
    # a marker in every fluid cell of the plate, those of the exposed cell of each column
    # forcing the flow ([coupling] marker_layers = 1)
    assert plate.n_markers == 50 * 25 * 5
    intact = np.zeros(plate.body.n_particles, bool)
    active = plate.active_markers(intact, scene["coupling"]["marker_layers"])
    assert np.count_nonzero(active) == 50 * 25
    # the thesis's bonds (Table 4.1): s0 = sqrt(5 G0 / (9 K delta)), K = 2 E / 3 (nu = 1/4),
    # delta = 2 x 1.04e-3 m: s0 = 0.1028; tau* = E s0 / 3 = 1.713 Pa (its eq. 5.8 gives 1.716
    # from s0 rounded to 0.103)
    delta = 2.0 * 0.125 / 12 * scene["units"]["length"]
    s0 = math.sqrt(5 * 1.32e-3 / (9 * (2 * 50.0 / 3) * delta))
    assert plate.material.critical_stretch == pytest.approx(s0, rel=1e-9)
    assert 50.0 * plate.material.critical_stretch / 3 == pytest.approx(1.713, abs=1e-3)


def test_the_shipped_state_is_a_developed_flow_over_the_plate_in_the_scenes_box():
    scene = scene_from_dict(_raw(), source=SCENE)
    state = load_state(scene.resolve(scene["flow"]["initial_state"]), scene)
    d = scene["domain"]
    u = state["U"].reshape(d["nz"], d["ny"], d["nx"], 3).astype(np.float64)
    above = u[5:]  # the fluid over the plate's 5 cells
    # the bulk velocity the solver's meanVelocityForce holds: 1
    assert above[..., 0].mean() == pytest.approx(1.0, abs=1e-6)
    # turbulent: the streamwise rms of a plane peaks in the buffer layer near 2.6 u_tau = 0.17
    # U_b (MKM at Re_tau 150, u_tau = 0.066 U_b); one snapshot of 50 x 25 points scatters by a
    # third about it, a laminar state would give 0
    assert 0.10 < above[..., 0].std(axis=(1, 2)).max() < 0.30
    assert np.abs(above[..., 2].mean(axis=(1, 2))).max() < 1e-2  # no mean wall-normal flow


@pytest.mark.openfoam
def test_a_few_windows_of_the_reduced_scene_give_the_solid_its_ramped_share(tmp_path):
    raw = _raw()
    spinup, windows = 2, 5
    raw["coupling"]["spinup_windows"] = spinup
    scene = scene_from_dict(raw, source=SCENE)
    write_case(scene, tmp_path)
    summary = CoupledRun(tmp_path, stream=None).run(max_windows=windows)
    assert summary.windows == windows
    ramp = raw["coupling"]["load_ramp_windows"]
    with h5py.File(tmp_path / "history.h5") as h:
        fluid_on_plate, solid = h["windows/force_n"][:], h["windows/solid_load_n"][:]
        broken = h["windows/bonds_broken"][:]
        steps = h["windows/steps"][:]
    assert (steps == raw["coupling"]["window_steps"]).all()
    # the streamwise drag of a turbulent channel's wall: positive in every window
    assert (fluid_on_plate[:, 0] > 0).all()
    # the coupled windows pass k / 115 of the fluid's load to the solid (the ramp)
    share = np.ones(windows)
    share[spinup:] = np.arange(1, windows - spinup + 1) / ramp
    scale = np.abs(fluid_on_plate[:, 0]).max()
    np.testing.assert_allclose(solid[:, 0], share * fluid_on_plate[:, 0], rtol=1e-12,
                               atol=1e-12 * scale)
    # 3 / 115 of the load: a mean shear strain of 1e-3 (tau / G, tau ~ 0.7 Pa, G = 20 Pa), 1 % of s0
    assert broken[-1] == 0
