"""Instability checks of a coupled run, after every window.

Explicit coupling can feed the solid's motion back into itself. After each window the coupler
looks for a blow-up (:func:`window_problem`: non-finite values, a fluid that cannot follow the
markers, an intact particle that jumped more than the horizon, a collapsed fluid time step) and
stops with :class:`CoupledInstability`, whose message says what to change. Once, at the first
coupled window, it warns when the window is long against the solid's fastest period and the
damping does not make the solid quasi-static within a window (:func:`window_phase_warning`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from coupler.coupling.plate import Plate
from coupler.exchange.protocol import Forces, State
from peridynamics.stability import lattice_max_frequency

__all__ = ["WINDOW_PHASE_LIMIT", "CoupledInstability", "WindowChecks", "window_phase_warning",
           "window_problem"]


WINDOW_PHASE_LIMIT = 0.5
"""Largest omega_max * window duration before the coupler warns, unless the damping,
(c + c_b) / rho_s * window, takes 3 e-folds or more of a window (then the solid is
quasi-static within a window). The solid's fastest mode turns this many radians in a window;
measured on the reduced erosion scene (damping 0.007 e-folds per window): 1.2 unstable, 0.24
stable."""


class CoupledInstability(RuntimeError):
    """The coupled solution blew up; the message says what was seen and what to change."""


def window_problem(forces: Forces, state: State, previous: State, spacing: float,
                   horizon_ratio: float, last_dt: float | None) -> str | None:
    """What makes a window's result a blow-up, or None.

    Non-finite forces or positions; a no-slip residual above twice the bulk velocity (no
    particle outruns the flow so); an intact particle (damage < 0.5) that moved more than the
    horizon in one window (damaged particles may be torn away); a fluid time step that
    collapsed by 1000x (a Courant blow-up).
    """
    if not (np.isfinite(forces.forces).all() and np.isfinite(state.positions).all()):
        return "non-finite forces or positions"
    if forces.residual > 2.0:
        return (f"the fluid cannot follow the markers (no-slip residual {forces.residual:.3g} "
                "U0, the plate moves faster than the flow)")
    intact = (state.damage < 0.5) & ~state.eroded
    jump = np.abs(state.positions - previous.positions)[intact].max(initial=0.0)
    if jump > horizon_ratio * spacing:
        return (f"an intact particle (damage < 0.5) moved {jump / spacing:.3g} dx in one "
                "window (more than the horizon)")
    if last_dt is not None and forces.steps:
        dt = forces.window_duration / forces.steps
        if dt < 1e-3 * last_dt:
            return f"the fluid's time step collapsed from {last_dt:.3g} to {dt:.3g} T0"
    return None


def window_phase_warning(plate: Plate, solid: dict, window_duration: float) -> str | None:
    """The warning for a window long against the solid's fastest period, or None.

    ``solid``: the scene's ``[solid]`` settings; ``window_duration``: the window (T0).
    """
    window_s = plate.scaling.time_to_solid(window_duration)
    omega_dt = lattice_max_frequency(plate.material) * window_s
    damped = (solid["damping"] + solid["background_damping"]) / solid["density"] * window_s
    if omega_dt > WINDOW_PHASE_LIMIT and damped < 3.0:
        return (f"warning: the window lasts {omega_dt:.2g} / omega_max of the solid "
                f"(above {WINDOW_PHASE_LIMIT}) and the damping takes only "
                f"{damped:.2g} e-folds of it: the exchange lags the solid's fastest "
                "motion and may feed it (channel_erosion_reduced.toml: 1.2 grew, "
                "0.24 held); lower [coupling] window_steps or raise [solid] damping")
    return None


class WindowChecks:
    """The checks after every window, and what they remember (the fluid's last time step).

    Parameters
    ----------
    plate
        The case's plate (its lattice spacing, horizon and fastest frequency).
    solid
        The scene's ``[solid]`` settings (damping, density).
    say
        Where the window-phase warning goes.
    """

    def __init__(self, plate: Plate, solid: dict, say: Callable[[str], None]) -> None:
        self.plate, self.solid, self.say = plate, solid, say
        self.last_dt: float | None = None  # the fluid's time step in the last window (T0)
        self.phase_checked = False

    def __call__(self, window: int, forces: Forces, state: State, previous: State,
                 coupled: bool) -> None:
        """Raise :class:`CoupledInstability` on a blow-up; warn once about a long window."""
        problem = window_problem(forces, state, previous, self.plate.material.spacing,
                                 self.plate.material.horizon_ratio, self.last_dt)
        if problem:
            raise CoupledInstability(
                f"window {window}: {problem}: lower [coupling] window_steps or "
                "load_relaxation, use scheme = 'serial-explicit', raise [solid] damping, or lower "
                "[time] max_courant; everything written so far is kept")
        if forces.steps:
            self.last_dt = forces.window_duration / forces.steps
        if coupled and not self.phase_checked:
            self.phase_checked = True
            warning = window_phase_warning(self.plate, self.solid, forces.window_duration)
            if warning:
                self.say(warning)
