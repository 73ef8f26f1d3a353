"""The solver's momentum predictor started from the option's u* + du gives the same step.

The immersed-boundary option solves the momentum predictor without the IBM force (u*), then
adds the source A du/V that makes the implicit predictor's answer u* + du (docs/physics.md).
With ``[plate] initial_guess = "predicted"`` it leaves U = u* + du for pimpleFoam's own momentum
solve, which is then already converged; with ``"previous"`` that solve starts from the previous
step's velocity, as before. Both stop at the same normalised residual, so their fields differ by
the solver's tolerance, not by a scheme: here the difference must shrink with the tolerance.

A laminar plate at Re 20 on 2 ranks (40 x 4 x 36 cells, split along x: the processor patches
cross the plate, so the source's coupling across them is in the test), from the laminar start
to t = 0.25 at Courant 0.9 (24 steps), fields written with 15 digits.
"""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

from coupler.foam.case import write_case
from coupler.foam.fields import read_internal_field
from coupler.foam.run import foam_environment, run_case
from coupler.foam.times import time_directories
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam

END = 0.25
_SOLVE = re.compile(r"^smoothSolver:  Solving for U[xyz], Initial residual = (\S+), "
                    r"Final residual = \S+, No Iterations (\d+)$", re.MULTILINE)


def plate_case(path, guess, tolerance):
    scene = scene_from_dict({
        "scene": {"name": f"ibm-initial-guess-{guess}"},
        "domain": {"lx": 1.25, "ly": 0.125, "lz": 1.125, "nx": 40, "ny": 4, "nz": 36},
        "flow": {"reynolds_bulk": 20.0, "initial": "laminar"},
        "time": {"end_time": END, "max_courant": 0.9, "write_interval": END},
        "solver": {"velocity_tolerance": tolerance},
        "plate": {"enabled": True, "height": 0.125, "iterations": 4, "initial_guess": guess},
    })
    write_case(scene, path, nranks=2)
    subprocess.run(["foamDictionary", str(path / "system" / "controlDict"), "-entry",
                    "writePrecision", "-set", "15"], check=True, capture_output=True,
                   env=foam_environment())
    run_case(path, nranks=2, stream=None)
    last = time_directories(path)[-1][1]
    # Per step: the option's predictor solve (3 components), then the solver's own; each
    # with its initial residual and its sweeps.
    solves = np.array(_SOLVE.findall((path / "log.pimpleFoam").read_text()), dtype=float)
    return read_internal_field(last / "U", scene.ncells), solves.reshape(-1, 2, 3, 2)


@pytest.mark.parametrize("tolerance", [1e-6, 1e-9])
def test_predicted_initial_guess_gives_the_step_to_the_solver_tolerance(tmp_path, tolerance):
    u_previous, solves_previous = plate_case(tmp_path / "previous", "previous", tolerance)
    u_predicted, solves_predicted = plate_case(tmp_path / "predicted", "predicted", tolerance)
    scale = np.abs(u_previous).max()
    difference = np.abs(u_predicted - u_previous).max() / scale
    sweeps_previous = int(solves_previous[:, 1, :, 1].sum())
    sweeps_predicted = int(solves_predicted[:, 1, :, 1].sum())
    start = solves_predicted[:, 1, :, 0]  # the solver's own solve's initial residuals
    print(f"tolerance {tolerance:g}, {len(start)} steps: max |U_predicted - U_previous| = "
          f"{difference:.2e} of max |U|; the solver's sweeps: previous {sweeps_previous}, "
          f"predicted {sweeps_predicted}; its largest initial residual {start.max():.2e}")
    # Each solve stops at a normalised residual below the tolerance and leaves an error of
    # that order in U, which the steps carry on: measured 5.8 and 3.2 tolerances after the 24
    # steps at 1e-6 and 1e-9. A different answer (a wrong source: du is of the order of U at
    # the plate) would leave a difference that does not shrink with the tolerance.
    assert difference < 20 * tolerance
    # The solver's own momentum solve starts where the option's predictor solve stopped: its
    # initial residual is that one's final residual (below the tolerance) changed only by the
    # source's share of the normalisation (seen: up to 1.8x). So it takes a sweep at most
    # where the predictor stopped just under the tolerance, far fewer than from the previous U.
    assert start.max() < 3 * tolerance
    assert sweeps_predicted < sweeps_previous / 4
