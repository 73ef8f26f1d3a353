"""The laminar channel's steady run against plane Poiseuille flow: how far its velocity and its
driving pressure gradient are from the analytic solution, and how far two runs of it are from
each other.

Between walls at z = 0 and 1 at bulk velocity 1 the steady flow is u(z) = 6 z (1 - z), with
the centreline velocity u_c = 1.5 and the driving pressure gradient 12 / Re (the shipped
``workflows/scenes/laminar_channel.toml``). The figures are those of
tests/foam/test_channel_laminar.py, and of ``benchmarks/fluid_checks.py`` that records them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupler.foam.fields import read_internal_field, read_scalar_entry
from coupler.foam.flow_state import cell_centres
from coupler.foam.times import time_directories
from coupler.scene import Scene

__all__ = ["CENTRELINE_VELOCITY", "final_state", "poiseuille_errors", "run_difference"]

#: u_c of plane Poiseuille flow at bulk velocity 1
CENTRELINE_VELOCITY = 1.5


def final_state(case: str | Path, n_cells: int) -> tuple[np.ndarray, float]:
    """The velocity field (n_cells, 3) and the driving pressure gradient G at the latest
    written time of a case."""
    last = time_directories(Path(case))[-1][1]
    u = read_internal_field(last / "U", n_cells)
    gradient = read_scalar_entry(last / "uniform" / "momentumSourceProperties", "gradient")
    return u, gradient


def poiseuille_errors(scene: Scene, case: str | Path) -> dict[str, float]:
    """The latest written time of a laminar channel run against plane Poiseuille flow:
    ``profile_error``, max |u - 6 z (1 - z)| / u_c over every cell; ``cross_stream``, the largest
    |v| or |w|; ``gradient_relative_off``, G / (12 / Re) - 1."""
    u, gradient = final_state(case, scene.ncells)
    _, _, z = cell_centres(scene)
    exact = 6.0 * z * (1.0 - z)
    expected = 12.0 / scene["flow"]["reynolds_bulk"]
    return {"profile_error": float(np.max(np.abs(u[:, 0] - exact)) / CENTRELINE_VELOCITY),
            "cross_stream": float(np.max(np.abs(u[:, 1:]))),
            "gradient": float(gradient),
            "gradient_relative_off": float(gradient / expected - 1.0)}


def run_difference(scene: Scene, case: str | Path, other: str | Path) -> dict[str, float]:
    """Two runs of one scene (serial and MPI) at their latest written times: the largest
    velocity difference over u_c and the relative difference of their pressure gradients."""
    u_a, g_a = final_state(case, scene.ncells)
    u_b, g_b = final_state(other, scene.ncells)
    return {"velocity_off_over_u_c": float(np.max(np.abs(u_a - u_b)) / CENTRELINE_VELOCITY),
            "gradient_relative_off": float(abs(g_a / g_b - 1.0))}
