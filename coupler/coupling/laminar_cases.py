"""The coupled laminar shear scene's cases and what they measure, shared by the tests of
tests/coupling/ and benchmarks/coupled_checks.py.

The scene (``workflows/scenes/coupled_laminar_shear.toml``: plane strain, Re 20, an elastic
plate under a laminar channel) has an answer for each of its checks: the plate's static top
displacement tau_w h_p / G, the solid's load equal to the fluid's force on the plate every
window, a similar scene's identical non-dimensional history, and a restarted run equal to the
uninterrupted one. The functions here derive the checks' scenes from the scene's dict (the
caller reads the shipped file) and read the figures from a run's ``history.h5`` and
checkpoints; the tests assert on them, the benchmark records them.
"""

from __future__ import annotations

import copy
from pathlib import Path

import h5py
import numpy as np

from coupler.coupling.checkpoint import latest_checkpoint
from coupler.coupling.run import CoupledRun
from coupler.foam.case import write_case
from coupler.scene import scene_from_dict

__all__ = ["FINER_PLATE_CELLS", "FINER_PLATE_DX", "RESTART_COMPARED", "finer_plate_scene",
           "history_rows",
           "nondimensional_history", "similar_scene", "solid_checkpoint_state",
           "static_deflection", "straight_and_resumed", "window_loads"]

#: the finer-lattice plate's thickness in fluid cells, and the fluid's cell size [L0]
FINER_PLATE_CELLS = 10
FINER_PLATE_DX = 0.03125
#: the history a restarted run and the uninterrupted one are compared by: the window numbers,
#: the surface displacements and the forces on the plate
RESTART_COMPARED = ("windows/index", "surface_displacement", "windows/force")


def static_deflection(case: Path, raw: dict) -> tuple[float, float, float]:
    """(top displacement, tau_w h_p / G, the top displacement 20 windows before) [m] of the
    run of scene dict ``raw`` in ``case``: the plate's mean streamwise surface displacement in
    the last window, against the static shear deflection with tau_w from the flow's own
    momentum balance (the window-mean force on the plate per unit area) and the PMB shear
    modulus G = E / (2 (1 + 1/4))."""
    with h5py.File(Path(case) / "history.h5") as h:
        force = h["windows/force"][-1]
        u_top = float(h["surface_displacement"][-1, :, 0].mean())
        u_before = float(h["surface_displacement"][-20, :, 0].mean())
        l0, u0, rho = (h["static"].attrs[k] for k in ("L0", "U0", "rho_f"))
    d, s = raw["domain"], raw["solid"]
    tau_w = force[0] / (d["lx"] * d["ly"]) * rho * u0**2
    shear_modulus = s["youngs_modulus"] / (2 * (1 + 0.25))  # PMB: nu = 1/4
    return u_top, float(tau_w * raw["plate"]["height"] * l0 / shear_modulus), u_before


def window_loads(case: Path) -> tuple[np.ndarray, np.ndarray]:
    """(the fluid's window-mean force on the plate, the total load the solid received) [N],
    one row (x, y, z) per window of the run in ``case``."""
    with h5py.File(Path(case) / "history.h5") as h:
        return h["windows/force_n"][:], h["windows/solid_load_n"][:]


def similar_scene(raw: dict, factor: float) -> dict:
    """Scene dict ``raw`` at ``factor`` times its velocity U0, with E and G0 times factor^2 and
    both dampings times factor: Re, Phi2, Phi3, PhiG and Phic kept (a new dict)."""
    similar = copy.deepcopy(raw)
    s = similar["solid"]
    similar["units"]["velocity"] = raw["units"]["velocity"] * factor
    s.update(youngs_modulus=s["youngs_modulus"] * factor**2,
             fracture_energy=s["fracture_energy"] * factor**2,
             damping=s["damping"] * factor,
             background_damping=s["background_damping"] * factor)
    return similar


def nondimensional_history(case: Path) -> dict[str, np.ndarray]:
    """The run's window-mean forces on the plate [rho_f U0^2 L0^2], surface displacements
    [L0] and window end times [T0]."""
    with h5py.File(Path(case) / "history.h5") as h:
        l0 = h["static"].attrs["L0"]
        return {"force": h["windows/force"][:],
                "displacement": h["surface_displacement"][:] / l0,
                "time": h["windows/time"][:]}


def finer_plate_scene(raw: dict, solid_layers: int, dimension: str = "plane_strain") -> dict:
    """Scene dict ``raw`` (in place; returned) with a plate :data:`FINER_PLATE_CELLS` fluid
    cells thick over a box of 10 cells in x, on ``solid_layers`` solid layers; ``"3d"``: a box
    of 5 x 5 cells and a 3D solid."""
    dx = FINER_PLATE_DX
    raw["domain"].update(lx=10 * dx, nx=10)
    raw["plate"].update(height=FINER_PLATE_CELLS * dx, solid_layers=solid_layers)
    if dimension == "3d":
        raw["domain"].update(lx=5 * dx, nx=5, ly=5 * dx, ny=5)
        raw["solid"]["dimension"] = "3d"
    return raw


def straight_and_resumed(raw: dict, root: Path, windows: int = 20,
                         stopped_after: int = 13) -> tuple[Path, Path, int]:
    """The run of scene dict ``raw`` for ``windows`` windows, uninterrupted (``root/straight``)
    and stopped after ``stopped_after`` windows, then restarted from its latest checkpoint up
    to the same window (``root/resumed``). Returns both cases and the window of the
    checkpoint the restart continued from."""
    straight, resumed = Path(root) / "straight", Path(root) / "resumed"
    write_case(scene_from_dict(raw), straight)
    write_case(scene_from_dict(raw), resumed)
    CoupledRun(straight, stream=None).run(max_windows=windows)
    CoupledRun(resumed, stream=None).run(max_windows=stopped_after)
    checkpoint = latest_checkpoint(resumed)
    if checkpoint is None:
        raise FileNotFoundError(f"{resumed}: no checkpoint after {stopped_after} windows")
    CoupledRun(resumed, stream=None, restart=True).run(max_windows=windows - checkpoint)
    return straight, resumed, checkpoint


def restarted_histories(raw: dict, root: Path, windows: int = 20, stopped_after: int = 13
                        ) -> tuple[Path, Path, int, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """:func:`straight_and_resumed`, and the two runs' :data:`RESTART_COMPARED` datasets:
    (straight case, resumed case, the checkpoint's window, straight rows, resumed rows)."""
    straight, resumed, checkpoint = straight_and_resumed(raw, root, windows, stopped_after)
    return (straight, resumed, checkpoint, history_rows(straight, RESTART_COMPARED),
            history_rows(resumed, RESTART_COMPARED))


def history_rows(case: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The datasets ``names`` of the run's ``history.h5``, whole."""
    with h5py.File(Path(case) / "history.h5") as h:
        return {name: h[name][:] for name in names}


def solid_checkpoint_state(case: Path, window: int) -> dict[str, np.ndarray]:
    """Every array of the solid's state in the run's checkpoint of ``window``."""
    with h5py.File(Path(case) / "checkpoints" / f"solid_{window}.h5") as f:
        return {name: f["state"][name][:] for name in f["state"]}
