"""The laminar plate whose momentum budget is checked forcing by forcing: its case, one steady
run per forcing, and what a run's plate does with the momentum it is given.

A rigid plate of 6 cell layers (h_p = 0.1875) under a channel of height 1 at 32 cells per
height, laminar at Re 20 and bulk velocity 1, steady by t = 20, the solver's momentum solve
started from the previous U (``[plate] initial_guess = "previous"``: the budget then closes to
1e-10). A run forces the flow with the top marker layer only (as a coupled plate at rest,
``[coupling] marker_layers = 1``), every layer (the rigid plate of a scene), or the top layer
and the interior held from some layers below it, at an interface offset, over a no-slip or a
slip bottom wall. The box's balance itself is :func:`coupler.immersed_wall.budget.momentum_balance`;
here are the plate's interior from the top marker layer down and its marker layers' shares of
the force. They are those of tests/immersed_wall/test_ibm_budget.py, and of
``benchmarks/fluid_checks.py`` that records them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupler.exchange.protocol import write_marker_file
from coupler.foam.case import MARKER_FILE, write_case
from coupler.foam.rigid_plate import plate_markers
from coupler.foam.run import run_case
from coupler.immersed_wall.budget import marker_layer_forces, momentum_balance, plate_layers
from coupler.scene import Scene, scene_from_dict

__all__ = ["CELLS", "DX", "H_P", "LAYERS", "LZ", "RE", "budget_plate_scene",
           "interior_from_top", "layer_force_shares", "run_forcing"]

RE = 20.0
CELLS = 32  # per channel height above the plate
LAYERS = 6
DX = 1.0 / CELLS
H_P = LAYERS * DX
LZ = 1.0 + H_P


def budget_plate_scene(offset: float = 0.0, base: str = "no_slip") -> Scene:
    """The plate's scene at ``[plate] interface_offset`` ``offset`` over a ``base`` bottom
    wall ("no_slip" or "slip")."""
    return scene_from_dict({
        "scene": {"name": "ibm-budget-laminar"},
        "domain": {"lx": 0.25, "ly": 0.125, "lz": LZ, "nx": 8, "ny": 4, "nz": CELLS + LAYERS},
        "flow": {"reynolds_bulk": RE, "initial": "laminar"},
        # viscous decay time 1 / (pi^2 nu) = 2: t = 20 leaves e^-10 of the start's error
        "time": {"end_time": 20.0, "max_courant": 0.9, "max_dt": 0.05, "write_interval": 10.0},
        # The budget is checked to 1e-6 (measured 1e-10): in a steady run that takes the
        # solver's own momentum solve from the previous U, which converges each step afresh.
        # Started from u* + du ("predicted", the default) the step keeps the option's predictor
        # solve's residual (below the U tolerance) and the budget closes to 2.6e-5 only
        # (tests/openfoam_case/test_ibm_initial_guess.py: the same step to the solver's tolerance).
        "plate": {"enabled": True, "height": H_P, "iterations": 16, "interface_offset": offset,
                  "initial_guess": "previous", "base": base},
    })


def run_forcing(case: str | Path, layers: int | None, offset: float = 0.0,
                interior_from: int = 0, base: str = "no_slip",
                interior_holds: str = "all") -> Scene:
    """Write the plate's case in ``case`` with the markers of one forcing and run it to its
    steady state: ``layers`` top marker layers forcing (None: every layer), and from
    ``interior_from`` layers below the surface (0: none) the interior holding ``interior_holds``
    ("all" or "tangential"). Returns the scene."""
    scene = budget_plate_scene(offset, base)
    case = Path(case)
    write_case(scene, case)
    write_marker_file(case / MARKER_FILE,
                      plate_markers(scene, layers, interior_from, interior_holds))
    run_case(case, stream=None)
    return scene


def interior_from_top(case: str | Path) -> np.ndarray:
    """The plane-mean streamwise velocity [U_b] of the plate's cell layers at the latest
    written time, from the top marker layer's cells down to the bottom wall's."""
    p = plate_layers(case)
    return p.mean[: p.plate_layers, 0][::-1]


def layer_force_shares(case: str | Path) -> np.ndarray:
    """Each marker layer's x-force over the force on the plate F_plate at the latest written
    time, the top layer first."""
    _z, fx, _active = marker_layer_forces(case)
    return fx[::-1] / momentum_balance(case).plate_force
