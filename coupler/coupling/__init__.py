"""The coupling room: a coupled run of the fluid and the solid, window by window.

- :mod:`~coupler.coupling.run`: :class:`CoupledRun`, the run loop;
- :mod:`~coupler.coupling.schemes`: one window's recipe per scheme (serial and parallel
  explicit, and the spin-up);
- :mod:`~coupler.coupling.peers`, :mod:`~coupler.coupling.fluid`,
  :mod:`~coupler.coupling.solid`: the two solver processes seen from the coupler;
- :mod:`~coupler.coupling.loads`: relaxation and the added-mass correction of the solid's loads;
- :mod:`~coupler.coupling.checks`: the instability checks after each window;
- :mod:`~coupler.coupling.checkpoint`: the coupler's state, its checkpoints, and restarts;
- :mod:`~coupler.coupling.recorder`, :mod:`~coupler.coupling.history`: the run's history;
- :mod:`~coupler.coupling.plate`: the plate (body, material, markers, loads);
- :mod:`~coupler.coupling.solid_process`: the solid process itself (its own program);
- :mod:`~coupler.coupling.laminar_cases`: the coupled laminar scene's verification cases,
  shared by the tests and ``benchmarks/coupled_checks.py``.

The public names below are imported on first use, so that the programs of this package
(``python -m coupler.coupling.solid_process``, ``python -m coupler.coupling.checkpoint``) start
without loading the others.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_HOME = {
    "CoupledRun": "run", "RunSummary": "run",
    "SCHEMES": "schemes", "scheme_named": "schemes",
    "CouplerState": "checkpoint", "latest_checkpoint": "checkpoint",
    "CoupledInstability": "checks", "window_problem": "checks",
    "added_mass_correction": "loads",
    "FluidFinished": "fluid", "FluidPeer": "fluid", "SolidPeer": "solid",
}

__all__ = ["SCHEMES", "CoupledInstability", "CoupledRun", "CouplerState", "FluidFinished",
           "FluidPeer", "RunSummary", "SolidPeer", "added_mass_correction", "latest_checkpoint",
           "scheme_named", "window_problem"]

if TYPE_CHECKING:
    from coupler.coupling.checkpoint import CouplerState, latest_checkpoint
    from coupler.coupling.checks import CoupledInstability, window_problem
    from coupler.coupling.fluid import FluidFinished, FluidPeer
    from coupler.coupling.loads import added_mass_correction
    from coupler.coupling.run import CoupledRun, RunSummary
    from coupler.coupling.schemes import SCHEMES, scheme_named
    from coupler.coupling.solid import SolidPeer


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
