"""The solid's loads from the fluid's forces: relaxation and the added-mass correction.

The fluid returns the window-mean force on each marker; the plate turns it into loads
b = f* F / dV per particle (the reaction: exactly minus what the fluid received,
:meth:`~coupler.coupling.plate.Plate.loads`). Before they reach the solid:

1. relaxation, b = omega b_fluid + (1 - omega) b_previous (``[coupling] load_relaxation``);
2. the ramp after the spin-up (``[coupling] load_ramp_windows``, :func:`load_ramp`);
3. the added-mass correction (``[coupling] added_mass``, :func:`added_mass_correction`).

Why the correction: the fluid's window-mean force holds the reaction of the fluid that the
markers dragged when their velocity changed from the last window's to this one's,
-rho_f w (dv/dt) (w: the dragged fluid's volume per particle volume, 1 to 8). Given to the solid
as it is, the solid's reply comes one window late and the exchange amplifies by w rho_f / rho_s
per window: explicit coupling fails for light solids and for isolated particles. The exposed
particles therefore get the inertia rho_s + rho_a (rho_a = C_a rho_f) and the load rho_a dv/dt
of the acceleration the fluid saw: at constant acceleration the two cancel exactly; a change of
acceleration is amplified by |rho_a - w rho_f| / (rho_s + rho_a) < 1 whenever
rho_a > w rho_f / 2.

What the fluid saw. On a solid lattice finer than the fluid's, the fluid sees only the markers'
motion, each marker the weighted mean of its particles' (:mod:`coupler.coupling.mapping`); its
reaction comes back through the loads' weights. The seen velocities are therefore the markers'
velocities shared back to the particles the same way
(:meth:`~coupler.coupling.plate.Plate.seen_velocities`), not the particles' own: a motion within
a fluid cell then gets no correction, as it gets no reaction. Built on the particles' own
velocities, the correction fed those motions by itself: rho_a a(t - window) on a mode of
frequency omega is a negative damping rho_a omega sin(omega window) / (2 (rho_s + rho_a)) the
fluid does nothing to cancel, and the thesis's lattice under the reduced box's fluid blew up
within 1-2 T0 of coupling, faster with shorter windows.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["added_mass_correction", "load_ramp", "relax", "with_base_drag"]


def with_base_drag(marker_force: np.ndarray, base_drag: np.ndarray,
                   active: np.ndarray) -> np.ndarray:
    """The markers' forces with the fluid's drag on the walls under the plate spread evenly
    over the active markers (``[coupling] solid_load = 'lower_boundary'``).

    The fluid between the plate's surface markers and the wall under it stands for the solid
    and is the model's. Left free (the surface markers force the flow), the markers' kernel
    pushes it back and the wall holds it: the markers' forces then hold more than the flow's
    drag on the plate, and the wall's drag (``base_drag``, the fluid's on the wall: backwards
    where the interior flows back) the difference. Their sum is the flow's drag on the whole lower boundary, the load a solid
    filling the plate would carry. The wall's drag is tangential and spread evenly over the
    active markers (equal volumes); the total is exact, its distribution the simplest one.
    """
    on = np.asarray(active, bool)
    if not on.any() or not np.any(base_drag):
        return marker_force
    out = np.array(marker_force, dtype=np.float64)
    out[on, :2] += np.asarray(base_drag, dtype=np.float64)[:2] / np.count_nonzero(on)
    return out


def relax(loads: np.ndarray, previous: np.ndarray | None, omega: float) -> np.ndarray:
    """b = omega b_fluid + (1 - omega) b_previous; the loads as they are for omega = 1 or
    without previous loads."""
    if omega < 1.0 and previous is not None:
        return omega * loads + (1.0 - omega) * previous
    return loads


def load_ramp(coupled_window: int, ramp_windows: int) -> float:
    """The share of the fluid's loads the solid gets in coupled window ``coupled_window`` (0:
    the first after the spin-up): (k + 1) / N for the first N = ``ramp_windows`` windows, then
    1 (N = 0: 1 from the start).

    A sudden release puts the whole wall stress on a plate at rest, and an undamped plate then
    swings to about twice its static deflection; loaded over a time long against its slowest
    period (a shear layer of thickness h: 4 h / c_s) it follows its static state instead. While
    the ramp lasts the solid gets less than the fluid's reaction (the history's
    ``solid_load_n`` is what it got), so momentum is not exchanged in full.
    """
    if ramp_windows <= 0 or coupled_window >= ramp_windows:
        return 1.0
    return (max(coupled_window, 0) + 1) / ramp_windows


def added_mass_correction(loads: np.ndarray, exposed: np.ndarray, added_density: float,
                          seen: np.ndarray, seen_before: np.ndarray,
                          duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Loads [N/m^3] and added density [kg/m^3] per particle for the added-mass correction.

    ``exposed``: indices of the particles the fluid loads; ``seen``/``seen_before``: per
    particle, the marker velocities [m/s] the fluid saw in this window and the one before
    (see the module's doc); ``duration`` [s].
    The exposed particles get ``added_density`` and the load ``added_density`` times the
    acceleration the fluid saw, (seen - seen_before) / duration; the others get neither.
    """
    rho_a = np.zeros(len(loads))
    rho_a[exposed] = added_density
    corrected = np.array(loads, dtype=np.float64, order="C")
    # one pass (numpy's row gathers and scatters by index cost 10x more: 21 600 of 100 800)
    _correct(corrected, np.ascontiguousarray(exposed, dtype=np.int64), added_density,
             np.ascontiguousarray(seen, dtype=np.float64),
             np.ascontiguousarray(seen_before, dtype=np.float64), duration)
    return corrected, rho_a


@nb.njit(cache=True)
def _correct(loads, exposed, added_density, seen, seen_before, duration):
    """loads[p] += added_density (seen[p] - seen_before[p]) / duration for p in ``exposed``."""
    for q in range(exposed.size):
        p = exposed[q]
        for k in range(loads.shape[1]):
            loads[p, k] += added_density * ((seen[p, k] - seen_before[p, k]) / duration)
