"""The coupled laminar scene's history is the one the coupler wrote before its code was moved.

``tests/data/coupled_laminar_reference.npz`` was written once, by the coupler at commit f181656
(before the coupling, channel and foam packages were split), from ``coupled_laminar_shear.toml``
run to t = 3 T0 with 2 spin-up windows, once with each scheme (stored under the schemes' old
names, serial and parallel). Restructuring the code must not change what a run computes: every
recorded quantity (times, forces, loads, displacements, damage, the exposed surface) must come
back the same.

The reference was computed with the fluid solver settings of its time (U to 1e-9 with one sweep
per residual check, the last pressure corrector to relTol 0, "corrected" Laplacians, the
solver's momentum predictor started from the previous U: the option's ``initialGuess
previous``); the test sets them in the case's dictionaries by hand, as a user may, so that it
checks the code and not the template's settings (which benchmarks/bench_solver_settings.py and
tests/openfoam_case/test_ibm_initial_guess.py check).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import DATA, SCENES, shipped_raw

from coupler.coupling import CoupledRun
from coupler.foam.case import write_case
from coupler.foam.run import foam_environment
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam

SCENE = SCENES / "coupled_laminar_shear.toml"
REFERENCE = DATA / "coupled_laminar_reference.npz"
WINDOW_FIELDS = ["index", "time", "time_s", "duration", "steps", "coupled", "force", "force_n",
                 "solid_load_n", "eroded", "bonds_broken", "residual"]
ARRAYS = ["surface_loads", "surface_displacement", "damage", "exposed_particle", "exposed_loads"]
EARLIER_SETTINGS = [("system/fvSolution", 'solvers/"(U|UFinal)"/tolerance', "1e-09"),
                    ("system/fvSolution", 'solvers/"(U|UFinal)"/nSweeps', "1"),
                    ("system/fvSolution", "solvers/pFinal/relTol", "0"),
                    ("system/fvSchemes", "laplacianSchemes/default", "Gauss linear corrected"),
                    ("system/fvSchemes", "snGradSchemes/default", "corrected"),
                    ("constant/fvOptions", "ibm/initialGuess", "previous")]


def pin_earlier_settings(case: Path) -> None:
    """The fluid solver settings the reference was computed with, set by foamDictionary."""
    env = foam_environment()
    for name, entry, value in EARLIER_SETTINGS:
        subprocess.run(["foamDictionary", str(case / name), "-entry", entry, "-set",
                        value], check=True, capture_output=True, env=env)


@pytest.mark.parametrize("scheme", ["serial-explicit", "parallel-explicit"])
def test_coupled_laminar_history_equals_the_reference(tmp_path, scheme):
    raw = shipped_raw(SCENE.name, time={"end_time": 3.0},
                      coupling={"scheme": scheme, "spinup_windows": 2, "checkpoint_every": 100})
    write_case(scene_from_dict(raw), tmp_path)
    pin_earlier_settings(tmp_path)
    summary = CoupledRun(tmp_path, stream=None).run()
    assert summary.ended_by == "end time"
    with np.load(REFERENCE) as ref, h5py.File(tmp_path / "history.h5") as h:
        names = [f"windows/{f}" for f in WINDOW_FIELDS] + ARRAYS
        for name in names:
            expected, got = ref[f"{scheme.split('-')[0]}/{name}"], h[name][:]
            assert got.shape == expected.shape, name
            # 1e-10 relative to the field's largest value: the same arithmetic in the same
            # order gives identical bits on one machine (seen: equal); the margin covers a
            # CPU whose numba build vectorises the solid's sums differently.
            scale = max(float(np.abs(expected).max(initial=0.0)), 1e-300)
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * scale, err_msg=name)
