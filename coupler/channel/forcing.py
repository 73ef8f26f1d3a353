"""The mean pressure gradient G that drives the channel at constant bulk velocity.

OpenFOAM's ``meanVelocityForce`` option adds the uniform gradient G that keeps the bulk
velocity fixed and records it (step 5 of the statistics, :mod:`coupler.channel.statistics`):

5. where the option recorded G, the momentum balance of the fluid between the walls gives
   ``2 tau_w = G (top_z - bottom_z)`` for a statistically steady flow, an estimate of the
   wall stress free of any wall fit (:mod:`coupler.channel.walls`).

G comes from the solver's logs, one value per time step, joined over continued runs by
:func:`coupler.foam.records.pressure_gradient_per_step`; otherwise from the option's state file
at the write times.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from coupler.channel.errors import StatsError
from coupler.foam.fields import FoamFileError, read_scalar_entry
from coupler.foam.records import pressure_gradient_per_step, solver_logs
from coupler.foam.times import time_directories, time_slack

__all__ = ["DEFAULT_OPTION_NAME", "SOLVER_LOG", "mean_pressure_gradient"]

SOLVER_LOG = "log.pimpleFoam"
#: Name of the meanVelocityForce fvOption in the generated cases.
DEFAULT_OPTION_NAME = "momentumSource"


def mean_pressure_gradient(
    case_dir: str | Path,
    times: Sequence[float],
    option_name: str = DEFAULT_OPTION_NAME,
) -> tuple[float | None, str]:
    """Time-mean pressure gradient applied by the ``meanVelocityForce`` option.

    The solver log prints ``pressure gradient = G`` at every corrector; the last one per
    time step is weighted by that step's dt over the window ``(times[0], times[-1]]``. When
    the log has no steps there, the mean of ``<time>/uniform/<option>Properties`` (entry
    ``gradient``, written by the option at every write time) over the snapshots is used.

    Parameters
    ----------
    case_dir : str or Path
        The case directory.
    times : sequence of float
        The snapshot times of the averaging window.
    option_name : str
        The fvOption's name in ``constant/fvOptions``.

    Returns
    -------
    gradient : float or None
        The mean gradient, None when neither source has it.
    source : str
        A one-line description of where it came from.
    """
    case_dir = Path(case_dir)
    if solver_logs(case_dir) and len(times) > 1:
        per_step = pressure_gradient_per_step(case_dir)
        steps = np.array(sorted(per_step))
        if steps.size > 1:
            dt = np.diff(steps, prepend=steps[0] - (steps[1] - steps[0]))
            slack = time_slack(times[-1])
            inside = (steps > times[0] + slack) & (steps <= times[-1] + slack)
            if inside.any():
                values = np.array([per_step[t] for t in steps[inside]])
                mean = float(np.sum(values * dt[inside]) / np.sum(dt[inside]))
                return mean, f"{SOLVER_LOG} ({int(inside.sum())} time steps, dt-weighted)"
    values = []
    for time, directory in time_directories(case_dir):
        if time not in times:
            continue
        props = directory / "uniform" / f"{option_name}Properties"
        if props.is_file() or props.with_name(props.name + ".gz").is_file():
            try:
                values.append(read_scalar_entry(props, "gradient"))
            except FoamFileError as error:
                raise StatsError(str(error)) from error
    if values:
        return (
            float(np.mean(values)),
            f"<time>/uniform/{option_name}Properties ({len(values)} snapshots)",
        )
    return None, f"not recorded (no {SOLVER_LOG} steps or uniform/{option_name}Properties)"
