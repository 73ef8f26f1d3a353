"""Coupling schemes: what one window trades between the fluid and the solid, and in what order.

Serial explicit (``serial-explicit``, earlier ``serial``), one window:

1. markers from the solid's state (SI -> fluid units) to the fluid;
2. the fluid advances ``window_steps`` steps and returns its window-mean marker forces;
3. loads b = f* F / dV (the reaction: exactly minus what the fluid received; relaxed, with the
   added-mass correction, :mod:`coupler.coupling.loads`) to the solid;
4. the solid advances the window's physical duration in stable substeps and returns its state.

Parallel explicit (``parallel-explicit``, earlier ``parallel``) sends the markers and the
previous window's loads at once, so that the fluid and the solid run at the same time; the
solid lags one window behind the fluid (the first coupled window gives it nothing yet).

Spin-up (the first ``spinup_windows`` windows, either scheme): the fluid flows over the plate at
rest; its loads are recorded, not given to the solid.

Each scheme is a function of a :class:`Coupling` (the peers, the plate, the solid's last state
and the coupler's state) and a :class:`WindowClock`; it returns the fluid's forces and the loads
the history records for the window.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from coupler.coupling.checkpoint import CouplerState
from coupler.coupling.fluid import FluidPeer
from coupler.coupling.loads import added_mass_correction, load_ramp, relax, with_base_drag
from coupler.coupling.plate import Plate
from coupler.coupling.solid import SolidPeer
from coupler.exchange.protocol import Forces, Markers, State

__all__ = ["SCHEMES", "SCHEME_ALIASES", "Coupling", "Scheme", "WindowClock",
           "parallel_explicit", "plate_at_rest", "scheme_named", "serial_explicit"]


class WindowClock:
    """Wall time of a window's parts [s], in the history's order: fluid, solid, exchange,
    coupler (the rest)."""

    PARTS = ("fluid", "solid", "exchange")

    def __init__(self) -> None:
        self.start = self._last = time.perf_counter()
        self.seconds = np.zeros(4)

    def lap(self, part: str) -> None:
        """The time since the last lap goes to ``part``."""
        now = time.perf_counter()
        self.seconds[self.PARTS.index(part)] += now - self._last
        self._last = now

    def total(self) -> np.ndarray:
        """The four parts; the coupler's is whatever the others leave of the window."""
        self.seconds[3] = time.perf_counter() - self.start - self.seconds[:3].sum()
        return self.seconds


@dataclass
class Coupling:
    """What a window works with: the peers, the plate, the solid's last state, the coupler's.

    ``settings`` are the scene's ``[coupling]`` keys.
    """

    plate: Plate
    settings: dict
    fluid: FluidPeer
    solid: SolidPeer
    memory: CouplerState
    state: State | None = None

    def markers(self) -> Markers:
        """Markers at the solid's particles, moving as the particles did over the last window
        (``marker_velocity = 'displacement'``) or as they do now (``'particle'``); at rest at
        the rest positions with ``wall_motion = 'fixed'`` (the eroded left out either way)."""
        assert self.state is not None
        if self.settings["wall_motion"] == "fixed":
            return self.markers_at_rest()
        velocity = self.state.velocities
        if self.settings["marker_velocity"] == "displacement" and self.memory.moved is not None:
            velocity = self.memory.moved  # the window-mean particle velocity
        return self._markers(self.state.positions, velocity)

    def markers_at_rest(self) -> Markers:
        """Markers at the particles' rest positions, not moving (the spin-up)."""
        ref = self.plate.body.reference_positions
        return self._markers(ref, np.zeros_like(ref))

    def _markers(self, positions: np.ndarray, velocity: np.ndarray) -> Markers:
        assert self.state is not None
        markers = self.plate.markers(positions, velocity, self.state.eroded,
                                     self.settings["window_steps"], 0.0,
                                     self.settings["marker_layers"] or None,
                                     self.settings["held_interior_from"],
                                     self.settings["held_interior_components"])
        self.memory.seen_before, self.memory.seen = \
            self.memory.seen, self.plate.seen_velocities(velocity, markers)
        return markers

    def remember_motion(self, previous: State) -> None:
        """The particles' window-mean velocity over the solid's window since ``previous``
        (kept when the solid did not move)."""
        state = self.state
        assert state is not None
        if state is not previous and state.time > previous.time:
            self.memory.moved = (state.positions - previous.positions) / \
                (state.time - previous.time)

    def fluid_loads(self, forces: Forces, markers: Markers) -> np.ndarray:
        """Loads b [N/m^3] on the particles: the reaction to the fluid's marker forces, with
        the base walls' drag spread over the active markers (``solid_load =
        'lower_boundary'``)."""
        marker_force = forces.forces
        if self.settings["solid_load"] == "lower_boundary":
            marker_force = with_base_drag(marker_force, forces.base_drag, markers.active)
        return self.plate.loads(marker_force, markers,
                                bool(self.settings["remove_mean_normal_load"]))

    def relaxed_loads(self, forces: Forces, markers: Markers) -> np.ndarray:
        """The fluid's loads relaxed against the ones the solid had last
        (``load_relaxation``); they become the solid's last loads. Within the first
        ``load_ramp_windows`` coupled windows the solid gets only their ramp's share."""
        loads = relax(self.fluid_loads(forces, markers), self.memory.relaxed,
                      float(self.settings["load_relaxation"]))
        self.memory.relaxed = loads
        share = load_ramp(self.memory.window - int(self.settings["spinup_windows"]),
                          int(self.settings["load_ramp_windows"]))
        return loads if share == 1.0 else share * loads

    def for_solid(self, loads: np.ndarray, markers: Markers, forces: Forces
                  ) -> tuple[np.ndarray, float, np.ndarray | None]:
        """(loads, duration [s], added density) for the solid's window: the window's duration in
        seconds and the added-mass correction (``added_mass``; None when it is 0)."""
        scaling = self.plate.scaling
        duration_s = scaling.time_to_solid(forces.window_duration)
        coefficient = float(self.settings["added_mass"])
        if coefficient == 0.0:
            return loads, duration_s, None
        exposed = self.plate.loaded_particles(markers.active)
        loads, rho_a = added_mass_correction(loads, exposed, coefficient * scaling.fluid_density,
                                             self.memory.seen, self.memory.seen_before,
                                             duration_s)
        return loads, duration_s, rho_a


Scheme = Callable[[Coupling, WindowClock], tuple[Forces, np.ndarray]]
"""A window's recipe: (coupling, clock) -> (the fluid's forces, the loads recorded)."""


def plate_at_rest(c: Coupling, clock: WindowClock) -> tuple[Forces, np.ndarray]:
    """Spin-up: the fluid flows over the plate at rest; its loads are recorded, not given."""
    markers = c.markers_at_rest()
    c.fluid.send_markers(markers)
    clock.lap("exchange")
    forces = c.fluid.receive_forces()
    clock.lap("fluid")
    clock.lap("solid")  # the solid rests
    return forces, c.fluid_loads(forces, markers)


def serial_explicit(c: Coupling, clock: WindowClock) -> tuple[Forces, np.ndarray]:
    """Markers to the fluid; fluid window; loads to the solid; solid window."""
    markers = c.markers()
    c.fluid.send_markers(markers)
    clock.lap("exchange")
    forces = c.fluid.receive_forces()
    clock.lap("fluid")
    loads = c.relaxed_loads(forces, markers)
    c.state = c.solid.advance(*c.for_solid(loads, markers, forces))
    clock.lap("solid")
    return forces, loads


def parallel_explicit(c: Coupling, clock: WindowClock) -> tuple[Forces, np.ndarray]:
    """Markers and the previous window's loads at once; both run; the solid one window behind."""
    markers = c.markers()
    c.fluid.send_markers(markers)
    behind = c.memory.pending()  # None in the first coupled window
    if behind is not None:
        c.solid.send_loads(*behind)
    clock.lap("exchange")
    forces = c.fluid.receive_forces()
    clock.lap("fluid")
    if behind is not None:
        c.state = c.solid.receive_state()
    clock.lap("solid")
    loads = c.relaxed_loads(forces, markers)
    c.memory.hold(*c.for_solid(loads, markers, forces))  # for the solid's next window
    return forces, loads


SCHEMES: dict[str, Scheme] = {"serial-explicit": serial_explicit,
                              "parallel-explicit": parallel_explicit}
"""The coupled windows' schemes by their ``[coupling] scheme`` name."""
SCHEME_ALIASES = {"serial": "serial-explicit", "parallel": "parallel-explicit"}
"""Earlier names of the schemes."""


def scheme_named(name: str) -> Scheme:
    """The scheme of a ``[coupling] scheme`` name (or an earlier name of it)."""
    try:
        return SCHEMES[SCHEME_ALIASES.get(name, name)]
    except KeyError:
        raise ValueError(f"[coupling] scheme = {name!r}: expected one of "
                         f"{', '.join(SCHEMES)} (or {', '.join(SCHEME_ALIASES)})") from None
