"""Instability checks of a coupled run, after every window.

Explicit coupling can feed the solid's motion back into itself. After each window the coupler
looks for a blow-up (:func:`window_problem`: non-finite values, a fluid that cannot follow the
markers, an intact particle that jumped more than the horizon, a collapsed fluid time step) and
for an oscillation that grows too slowly to jump in one window (:class:`GrowthWatch`: the
kinetic energy of the undamaged particles, and the no-slip residual with it, over blocks of
``[coupling] growth_windows`` windows and longer against everything before them), and stops with
:class:`CoupledInstability`, whose message says what to change. Once, at the first coupled
window, it warns when the window is long against the solid's fastest period and the damping does
not make the solid quasi-static within a window (:func:`window_phase_warning`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

import numba as nb
import numpy as np

from coupler.coupling.plate import Plate
from coupler.exchange.protocol import Forces, State
from coupler.scene import SCHEMA
from peridynamics.stability import lattice_max_frequency

__all__ = ["COMING_APART", "GROWTH_FACTOR", "GROWTH_SCALES", "GROWTH_WINDOWS", "WINDOW_PHASE_LIMIT",
           "CoupledInstability", "GrowthWatch", "WindowChecks", "growth_remedies",
           "undamaged_kinetic_energy",
           "window_phase_warning", "window_problem"]


WINDOW_PHASE_LIMIT = 0.6
"""Largest omega * window duration before the coupler warns, unless the damping,
(c + c_b) / rho_s * window, takes 3 e-folds or more of a window (then the solid is
quasi-static within a window). omega is the fastest motion the markers show: omega_max of the
solid on the fluid's lattice; on a finer lattice omega_max ds / dx (the markers average the
particles of a fluid cell, so no shorter wave reaches the fluid, and the lattice's long waves
travel at a speed: omega ~ 1 / wavelength). Measured with little damping (0.001-0.007 e-folds
a window): the reduced erosion scene on the fluid's lattice (its form until 2026-12-18) 1.2
unstable, 0.24 stable; the thesis's lattice under the 40-cell fluid (ds / dx = 1 / 2.4, the
unbreakable E = 50 Pa plate) 0.24, 0.36, 0.48 and 0.60 (2-5 steps) held 190-475 coupled
windows, 0.73 (6 steps) lost an intact particle to the lag after 68, and the E = 500 Pa plate
0.40 held 800 windows where 0.79 tore locally
(docs/investigations/2026-12-18-thesis-lattice-under-the-reduced-fluid.md)."""


COMING_APART = "while the plate comes apart"
"""How :func:`window_problem` names a plate that outruns the flow once particles have detached:
the plate's own failure, which :class:`WindowChecks` reports without blaming the window."""


GROWTH_FACTOR: float = SCHEMA["coupling"]["growth_factor"].default
"""Default ``[coupling] growth_factor``: how much the watched energy (and the residual) may grow
over the last block of windows above everything before it. A plate loaded from rest by bounded
loads gains energy at most as t^2 (its speed at most as the impulse): 4x at most while the
windows before the block are at least as many as in it. Measured (``erosim bench`` cases and the
reduced erosion scene): the stable runs stay below 3; the C_a = 8 density runs, which grow about
10 % per window, pass 10 fourteen to sixty-five windows before an intact particle jumped past
the horizon."""

GROWTH_WINDOWS: int = SCHEMA["coupling"]["growth_windows"].default
"""Default ``[coupling] growth_windows``: the shortest block compared with all windows before it
(every longer block up to 8 times it is compared too, so that a slow growth is found in a long
run: down to 1.5 % per window in energy); 0 switches the watch off. Longer than the soft bench
plate's fundamental period (17 windows of 5 steps), so that one block holds a whole oscillation;
a growth of 12 % per window passes 10x in 21 windows."""

GROWTH_SCALES = (1, 2, 4, 8)
"""The residual's block lengths, in multiples of ``growth_windows`` (the energy's: every length
from the first to the last)."""


def undamaged_kinetic_energy(state: State, plate: Plate) -> float:
    """Kinetic energy [J] of the free particles with no broken bond, from STATE's velocities.

    rho_s V |v|^2 / 2 (the added mass left out: the same weights every window). Damaged
    particles are left out: on the reduced erosion scene their motion makes the solid's total
    kinetic energy grow 2.8x in 20 windows as the surface tears, while that of the undamaged
    ones stays flat.
    """
    watched = ~plate.body.anchored & ~state.eroded & (state.damage == 0.0)
    v2 = np.einsum("ij,ij->i", state.velocities, state.velocities)  # no masked copies
    # every particle of a plate has the material's volume
    return 0.5 * plate.material.density * plate.material.particle_volume * float(
        np.where(watched, v2, 0.0).sum())


class CoupledInstability(RuntimeError):
    """The coupled solution blew up; the message says what was seen and what to change."""


def window_problem(forces: Forces, state: State, previous: State, spacing: float,
                   horizon_ratio: float, last_dt: float | None) -> str | None:
    """What makes a window's result a blow-up, or None.

    Non-finite forces or positions; a no-slip residual above twice the bulk velocity (no
    particle outruns the flow so; once particles have detached, the plate coming apart); an
    intact particle (damage < 0.5) that moved more than the horizon in one window (damaged
    particles may be torn away); a fluid time step that collapsed by 1000x (a Courant blow-up).
    """
    if not (np.isfinite(forces.forces).all() and np.isfinite(forces.base_drag).all()):
        return "non-finite forces in FORCES from the fluid"
    finite, jump = _largest_intact_move(
        np.ascontiguousarray(state.positions, dtype=np.float64),
        np.ascontiguousarray(previous.positions, dtype=np.float64),
        np.ascontiguousarray(state.damage, dtype=np.float64),
        np.ascontiguousarray(state.eroded, dtype=np.bool_))
    if not finite:
        return "non-finite positions in STATE from the solid"
    if forces.residual > 2.0:
        detached = int(np.count_nonzero(state.eroded))
        if detached:
            return (f"the fluid cannot follow the markers (no-slip residual "
                    f"{forces.residual:.3g} U0) {COMING_APART} ({detached} "
                    "particles detached so far): its torn parts move faster than the flow")
        return (f"the fluid cannot follow the markers (no-slip residual {forces.residual:.3g} "
                "U0, the plate moves faster than the flow)")
    if jump > horizon_ratio * spacing:
        return (f"an intact particle (damage < 0.5) moved {jump / spacing:.3g} dx in one "
                "window (more than the horizon)")
    if last_dt is not None and forces.steps:
        dt = forces.window_duration / forces.steps
        if dt < 1e-3 * last_dt:
            return f"the fluid's time step collapsed from {last_dt:.3g} to {dt:.3g} T0"
    return None


@nb.njit(cache=True)
def _largest_intact_move(positions, previous, damage, eroded):
    """(all positions finite, the largest |component| of an intact particle's move [m]);
    intact: damage < 0.5 and not eroded. One pass, no whole-plate temporaries."""
    finite = True
    jump = 0.0
    for i in range(positions.shape[0]):
        watch = damage[i] < 0.5 and not eroded[i]
        for k in range(positions.shape[1]):
            x = positions[i, k]
            if not np.isfinite(x):
                finite = False
            elif watch:
                jump = max(jump, abs(x - previous[i, k]))
    return finite, jump


def window_phase_warning(plate: Plate, solid: dict, window_duration: float) -> str | None:
    """The warning for a window long against the fastest period the markers show, or None
    (:data:`WINDOW_PHASE_LIMIT`).

    ``solid``: the scene's ``[solid]`` settings; ``window_duration``: the window (T0).
    """
    window_s = plate.scaling.time_to_solid(window_duration)
    lattice = plate.lattice
    shown = 1.0 if lattice is None else min(1.0, lattice.spacing / lattice.dx)
    omega_dt = lattice_max_frequency(plate.material) * shown * window_s
    damped = (solid["damping"] + solid["background_damping"]) / solid["density"] * window_s
    if omega_dt > WINDOW_PHASE_LIMIT and damped < 3.0:
        fastest = "omega_max of the solid" if shown == 1.0 else \
            f"the fastest motion the markers show (omega_max ds / dx = {shown:.3g} omega_max)"
        return (f"warning: the window lasts {omega_dt:.2g} / {fastest} "
                f"(above {WINDOW_PHASE_LIMIT}) and the damping takes only "
                f"{damped:.2g} e-folds of it: the exchange lags the solid's fastest "
                "motion and may feed it (measured: 0.24-0.60 held, 0.73-1.2 grew); lower "
                "[coupling] window_steps or raise [solid] damping")
    return None


def growth_remedies(scheme: str, plate_base: str) -> str:
    """What to change when the growth watch stops a run, for its ``[coupling] scheme`` and
    ``[plate] base``."""
    out = ["lower [coupling] window_steps", "raise [solid] damping",
           "raise [coupling] added_mass C_a (a light solid)"]
    if scheme != "serial-explicit":
        out.append("use scheme = 'serial-explicit'")
    if plate_base == "slip":  # the reduced erosion scene grew so, held by the no-slip base
        out.append("set [plate] base = 'no_slip' (the slip base leaves the fluid inside the "
                   "plate without friction)")
    return ", ".join(out[:-1]) + ", or " + out[-1]


class GrowthWatch:
    """An oscillation growing over windows: the undamaged particles' kinetic energy, and the
    no-slip residual with it.

    After every coupled window it takes the kinetic energy of the particles with no broken bond
    (:func:`undamaged_kinetic_energy`; a torn particle's motion is physical, as for the horizon
    check) and the fluid's largest no-slip residual (FORCES). For every block of the last m
    windows, ``windows`` <= m <= 8 ``windows``, with at least m coupled windows before it, the
    run is stopped when the largest energy of the block exceeds ``factor`` x the largest of every
    coupled window before it, or when (m = ``windows`` x :data:`GROWTH_SCALES`) the block's
    median residual exceeds ``factor`` x every earlier block's median while the energy grew by
    sqrt(``factor``) (an oscillation of the
    undamaged plate that the fluid cannot follow). The running largest value, not the block just
    before, is the reference, so an oscillation whose energy passes through zero (an undamped
    plate at rest once a period) does not read as growth. The residual alone does not stop a
    run: it rises as the surface tears and particles detach (on the reduced erosion scene from
    1e-3 to 6e-2 U0 over the first 34 detachments, while the undamaged kinetic energy fell), and
    its median ignores the single window in which it jumps at a detachment. A checkpoint keeps
    its memory (:meth:`memory`, :meth:`restore`): a restarted run watches as the uninterrupted
    one did.

    Parameters
    ----------
    factor
        Growth that stops the run (> 1).
    windows
        The shortest block [windows]; 0 switches the watch off.
    """

    def __init__(self, factor: float = GROWTH_FACTOR, windows: int = GROWTH_WINDOWS) -> None:
        if not factor > 1.0:
            raise ValueError(f"growth factor = {factor!r}: expected > 1")
        if windows < 0:
            raise ValueError(f"growth windows = {windows!r}: expected >= 0")
        self.factor, self.windows = float(factor), int(windows)
        longest = max(self.windows, 1) * GROWTH_SCALES[-1]
        self.seen = 0  # coupled windows watched
        # the last windows' watched kinetic energy [J], and the largest up to each of them
        self.energy: deque[float] = deque(maxlen=longest)
        self.energy_peak: deque[float] = deque(maxlen=longest + 1)
        self.residual: deque[float] = deque(maxlen=longest)  # the no-slip residual (U0)
        # per block length m: the largest block median up to each of the last m + 1 windows
        self.median_peak = {m: deque(maxlen=m + 1) for m in self._scales()}

    def _scales(self) -> list[int]:
        return [self.windows * k for k in GROWTH_SCALES] if self.windows > 0 else []

    def __call__(self, energy: float, residual: float) -> str | None:
        """Add one coupled window; what grew (a sentence), or None."""
        if self.windows <= 0:
            return None
        self.seen += 1
        self.energy.append(float(energy))
        peak = self.energy_peak[-1] if self.energy_peak else 0.0
        self.energy_peak.append(max(peak, float(energy)))
        self.residual.append(float(residual))
        medians = self._residual_medians()
        # every block length m from growth_windows to 8 x as long with >= m windows before it
        top = min(len(self.energy), self.seen // 2)
        if top < self.windows:
            return None
        lengths = np.arange(self.windows, top + 1)
        largest = np.maximum.accumulate(np.asarray(self.energy)[::-1])[lengths - 1]
        before = np.asarray(self.energy_peak)[-1 - lengths]
        ratio = np.divide(largest, before, out=np.zeros(len(lengths)), where=before > 0.0)
        k = int(np.argmax(ratio))
        if ratio[k] > self.factor:
            return self._grew(f"the undamaged particles' kinetic energy grew {ratio[k]:.3g}x in "
                              f"{lengths[k]} windows (largest {largest[k]:.3g} J against "
                              f"{before[k]:.3g} J in all coupled windows before")
        for m, (median, earlier) in medians.items():
            grown = ratio[m - self.windows] if m <= top else 0.0
            if earlier > 0.0 and median > self.factor * earlier and grown > math.sqrt(self.factor):
                return self._grew(f"the no-slip residual grew {median / earlier:.3g}x in {m} "
                                  f"windows (median {median:.3g} U0 against {earlier:.3g} U0 in "
                                  "all coupled windows before) and the undamaged particles' "
                                  f"kinetic energy {grown:.3g}x")
        return None

    def _residual_medians(self) -> dict[int, tuple[float, float]]:
        """Per block length m with m windows before it: the last block's median residual and
        the largest median of the blocks that ended before it."""
        out = {}
        for m, peaks in self.median_peak.items():
            if self.seen < m:
                continue
            median = float(np.median(list(self.residual)[-m:]))
            peaks.append(max(peaks[-1], median) if peaks else median)
            if self.seen >= 2 * m:
                out[m] = (median, peaks[0])
        return out

    def _grew(self, what: str) -> str:
        return (f"{what}; [coupling] growth_factor = {self.factor:g}, growth_windows = "
                f"{self.windows})")

    def memory(self) -> dict[str, np.ndarray]:
        """What the watch remembers, as arrays (a checkpoint keeps them)."""
        out = {"seen": np.array(self.seen), "energy": np.array(self.energy, float),
               "energy_peak": np.array(self.energy_peak, float),
               "residual": np.array(self.residual, float)}
        out.update({f"median_peak_{m}": np.array(peaks, float)
                    for m, peaks in self.median_peak.items()})
        return out

    def restore(self, memory: Mapping[str, np.ndarray]) -> None:
        """Take up what :meth:`memory` gave (of a watch with the same settings)."""
        self.seen = int(memory["seen"])
        for name in ("energy", "energy_peak", "residual"):
            kept: deque[float] = getattr(self, name)
            kept.clear()
            kept.extend(np.asarray(memory[name], float).tolist())
        for m, peaks in self.median_peak.items():
            peaks.clear()
            peaks.extend(np.asarray(memory.get(f"median_peak_{m}", []), float).tolist())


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
    coupling
        The scene's ``[coupling]`` settings (``growth_factor``, ``growth_windows``); None: the
        defaults :data:`GROWTH_FACTOR` and :data:`GROWTH_WINDOWS`.
    """

    def __init__(self, plate: Plate, solid: dict, say: Callable[[str], None],
                 coupling: Mapping[str, Any] | None = None, plate_base: str = "no_slip") -> None:
        self.plate, self.solid, self.say = plate, solid, say
        self.scheme = (coupling or {}).get("scheme", "serial-explicit")
        self.plate_base = plate_base
        self.last_dt: float | None = None  # the fluid's time step in the last window (T0)
        self.phase_checked = False
        coupling = coupling or {}
        self.growth = GrowthWatch(coupling.get("growth_factor", GROWTH_FACTOR),
                                  coupling.get("growth_windows", GROWTH_WINDOWS))

    def memory(self) -> dict[str, np.ndarray]:
        """What the checks remember (the last time step, the warning given, the growth watch),
        as arrays for a checkpoint."""
        return {"last_dt": np.array(np.nan if self.last_dt is None else self.last_dt),
                "phase_checked": np.array(self.phase_checked),
                **{f"growth_{k}": v for k, v in self.growth.memory().items()}}

    def restore(self, memory: Mapping[str, np.ndarray]) -> None:
        """Take up what :meth:`memory` gave: a restart checks as the uninterrupted run did."""
        last_dt = float(memory["last_dt"])
        self.last_dt = None if math.isnan(last_dt) else last_dt
        self.phase_checked = bool(memory["phase_checked"])
        self.growth.restore({k[len("growth_"):]: v for k, v in memory.items()
                             if k.startswith("growth_")})

    def __call__(self, window: int, forces: Forces, state: State, previous: State,
                 coupled: bool) -> None:
        """Raise :class:`CoupledInstability` on a blow-up; warn once about a long window."""
        problem = window_problem(forces, state, previous, self.plate.material.spacing,
                                 self.plate.material.horizon_ratio, self.last_dt)
        if problem and COMING_APART in problem:  # the plate's own failure ends the run
            raise CoupledInstability(
                f"window {window}: {problem}. The run ends here, everything written so far is "
                "kept; if the plate was intact until a few windows ago and tore in one, the "
                "window may have fed it: lower [coupling] window_steps or raise [solid] "
                "damping")
        if problem:
            scheme = "" if self.scheme == "serial-explicit" else \
                "use scheme = 'serial-explicit', "
            raise CoupledInstability(
                f"window {window}: {problem}: lower [coupling] window_steps or "
                f"load_relaxation, {scheme}raise [solid] damping, or lower "
                "[time] max_courant; everything written so far is kept")
        if forces.steps:
            self.last_dt = forces.window_duration / forces.steps
        grown = self.growth(undamaged_kinetic_energy(state, self.plate),
                            forces.residual) if coupled else None
        if grown:
            raise CoupledInstability(
                f"window {window}: {grown} (the solid's kinetic + strain energy is now "
                f"{state.kinetic_energy + state.strain_energy:.3g} J): the explicit coupling "
                f"feeds an oscillation of the plate; {growth_remedies(self.scheme, self.plate_base)}"
                "; if the growth is physical, raise growth_factor or set growth_windows = 0; "
                "everything written so far is kept")
        if coupled and not self.phase_checked:
            self.phase_checked = True
            warning = window_phase_warning(self.plate, self.solid, forces.window_duration)
            if warning:
                self.say(warning)
