"""One coupling window's recipe, and its variants (the schemes).

A window, serial explicit (``serial-explicit``):

1. **markers**: from the solid's last state (SI -> fluid units, :meth:`Plate.markers`), with
   the velocity of each particle the fluid will see of them (:meth:`Plate.seen_velocities`);
2. **fluid**: the fluid advances ``window_steps`` steps with them and returns its window-mean
   marker forces;
3. **loads**: the reaction b = f* F / dV on the particles (with the base walls' drag for
   ``solid_load = 'lower_boundary'``), relaxed against the last loads given, ramped after the
   spin-up (:mod:`coupler.coupling.loads`);
4. **solid**: the solid advances the window's physical duration with them (and the added-mass
   correction) and returns its new state.

The variants: parallel explicit (``parallel-explicit``) sends the markers and the previous
window's loads at once, so the solid's step 4 of the last window runs beside the fluid's step
2 of this one (the solid one window behind; the first coupled window gives it nothing yet). The
spin-up (the first ``spinup_windows`` windows) does steps 1-3 with the markers at rest and
records the loads without giving them.

Each variant is a function ``(coupling, memory, state, clock) -> Window``: what the window
starts from comes in (the coupler's :class:`CouplerState`, the solid's last state), what it ends
with comes out (the fluid's forces, the loads recorded, the solid's new state, the new memory);
the markers travel with the eroded flags they were made from (:class:`PlacedMarkers`), whose
weights carry the loads back. Nothing is left on an object for a later call to read.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from coupler.coupling.checkpoint import CouplerState
from coupler.coupling.fluid import FluidPeer
from coupler.coupling.loads import added_mass_correction, load_ramp, relax, with_base_drag
from coupler.coupling.plate import Plate
from coupler.coupling.solid import SolidPeer
from coupler.exchange.protocol import Forces, Markers, State

__all__ = ["SCHEMES", "Coupling", "PlacedMarkers", "Scheme", "Window", "WindowClock",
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


@dataclass(frozen=True)
class Coupling:
    """What every window works with: the plate, the scene's ``[coupling]`` keys, the peers."""

    plate: Plate
    settings: dict
    fluid: FluidPeer
    solid: SolidPeer


@dataclass(frozen=True)
class PlacedMarkers:
    """A window's markers with the eroded flags they were made from (their weights carry the
    loads back to the particles) and, per particle, the marker velocity the fluid sees [m/s]."""

    markers: Markers
    eroded: np.ndarray
    seen: np.ndarray


@dataclass(frozen=True)
class Window:
    """What a window ends with: the fluid's forces, the loads the history records [N/m^3], the
    solid's state and the coupler's memory for the next window."""

    forces: Forces
    loads: np.ndarray
    state: State
    memory: CouplerState


# ------------------------------------------------------------------------------ the steps

def place_markers(c: Coupling, memory: CouplerState, state: State,
                  at_rest: bool = False) -> PlacedMarkers:
    """Step 1: markers at the solid's particles, moving as the particles did over the last
    window (``marker_velocity = 'displacement'``) or as they do now (``'particle'``); at rest
    at the rest positions in the spin-up (``at_rest``) or with ``wall_motion = 'fixed'`` (the
    eroded left out either way)."""
    s, plate = c.settings, c.plate
    if at_rest or s["wall_motion"] == "fixed":
        positions = plate.body.reference_positions
        velocity = np.zeros_like(positions)
    else:
        positions, velocity = state.positions, state.velocities
        if s["marker_velocity"] == "displacement" and memory.moved is not None:
            velocity = memory.moved  # the window-mean particle velocity
    eroded = np.array(state.eroded, bool)
    markers = plate.markers(positions, velocity, eroded, s["window_steps"], 0.0,
                            s["marker_layers"] or None, s["held_interior_from"],
                            s["held_interior_components"])
    return PlacedMarkers(markers, eroded, plate.seen_velocities(velocity, markers, eroded))


def _seen(memory: CouplerState, placed: PlacedMarkers) -> CouplerState:
    """The memory with this window's seen velocities, the last window's before them."""
    return replace(memory, seen_before=memory.seen, seen=placed.seen)


def reaction_loads(c: Coupling, forces: Forces, placed: PlacedMarkers) -> np.ndarray:
    """Step 3's reaction: loads b [N/m^3] on the particles from the fluid's marker forces,
    with the base walls' drag spread over the active markers (``solid_load =
    'lower_boundary'``)."""
    marker_force = forces.forces
    if c.settings["solid_load"] == "lower_boundary":
        marker_force = with_base_drag(marker_force, forces.base_drag, placed.markers.active)
    return c.plate.loads(marker_force, placed.markers, placed.eroded,
                         bool(c.settings["remove_mean_normal_load"]))


def solid_loads(c: Coupling, memory: CouplerState, forces: Forces,
                placed: PlacedMarkers) -> tuple[np.ndarray, CouplerState]:
    """Step 3: the reaction relaxed against the loads the solid had last (``load_relaxation``;
    the memory keeps them for the next window), of which the solid gets the ramp's share within
    the first ``load_ramp_windows`` coupled windows; returns (the loads given, the memory)."""
    s = c.settings
    loads = relax(reaction_loads(c, forces, placed), memory.relaxed, float(s["load_relaxation"]))
    share = load_ramp(memory.window - int(s["spinup_windows"]), int(s["load_ramp_windows"]))
    return (loads if share == 1.0 else share * loads), replace(memory, relaxed=loads)


def for_solid(c: Coupling, memory: CouplerState, loads: np.ndarray, placed: PlacedMarkers,
              forces: Forces) -> tuple[np.ndarray, float, np.ndarray | None]:
    """Step 4's input: (loads, duration [s], added density) for the solid's window, with the
    added-mass correction (``added_mass``; None when it is 0) of the acceleration the fluid saw
    between the memory's two windows."""
    scaling = c.plate.scaling
    duration_s = scaling.time_to_solid(forces.window_duration)
    coefficient = float(c.settings["added_mass"])
    if coefficient == 0.0:
        return loads, duration_s, None
    exposed = c.plate.loaded_particles(placed.markers.active, placed.eroded)
    loads, rho_a = added_mass_correction(loads, exposed, coefficient * scaling.fluid_density,
                                         memory.seen, memory.seen_before, duration_s)
    return loads, duration_s, rho_a


def _moved(memory: CouplerState, state: State, previous: State) -> CouplerState:
    """The memory with the particles' window-mean velocity over the solid's window from
    ``previous`` to ``state`` (kept when the solid did not move)."""
    if state is not previous and state.time > previous.time:
        return replace(memory, moved=(state.positions - previous.positions)
                       / (state.time - previous.time))
    return memory


# ------------------------------------------------------------------------------ the variants

Scheme = Callable[[Coupling, CouplerState, State, WindowClock], Window]
"""A window's recipe: (coupling, memory, the solid's last state, clock) -> :class:`Window`."""


def plate_at_rest(c: Coupling, memory: CouplerState, state: State,
                  clock: WindowClock) -> Window:
    """Spin-up: the fluid flows over the plate at rest; its loads are recorded, not given."""
    placed = place_markers(c, memory, state, at_rest=True)
    c.fluid.send_markers(placed.markers)
    clock.lap("exchange")
    forces = c.fluid.receive_forces()
    clock.lap("fluid")
    clock.lap("solid")  # the solid rests
    return Window(forces, reaction_loads(c, forces, placed), state, _seen(memory, placed))


def serial_explicit(c: Coupling, memory: CouplerState, state: State,
                    clock: WindowClock) -> Window:
    """Markers to the fluid; fluid window; loads to the solid; solid window."""
    placed = place_markers(c, memory, state)
    memory = _seen(memory, placed)
    c.fluid.send_markers(placed.markers)
    clock.lap("exchange")
    forces = c.fluid.receive_forces()
    clock.lap("fluid")
    loads, memory = solid_loads(c, memory, forces, placed)
    after = c.solid.advance(*for_solid(c, memory, loads, placed, forces))
    clock.lap("solid")
    return Window(forces, loads, after, _moved(memory, after, state))


def parallel_explicit(c: Coupling, memory: CouplerState, state: State,
                      clock: WindowClock) -> Window:
    """Markers and the previous window's loads at once; both run; the solid one window behind."""
    placed = place_markers(c, memory, state)
    memory = _seen(memory, placed)
    c.fluid.send_markers(placed.markers)
    behind = memory.pending()  # None in the first coupled window
    if behind is not None:
        c.solid.send_loads(*behind)
    clock.lap("exchange")
    forces = c.fluid.receive_forces()
    clock.lap("fluid")
    after = c.solid.receive_state() if behind is not None else state
    clock.lap("solid")
    loads, memory = solid_loads(c, memory, forces, placed)
    memory = memory.holding(*for_solid(c, memory, loads, placed, forces))  # the solid's next
    return Window(forces, loads, after, _moved(memory, after, state))


SCHEMES: dict[str, Scheme] = {"serial-explicit": serial_explicit,
                              "parallel-explicit": parallel_explicit}
"""The coupled windows' schemes by their ``[coupling] scheme`` name (the scene maps the
earlier names, serial and parallel, to these)."""


def scheme_named(name: str) -> Scheme:
    """The scheme of a ``[coupling] scheme`` name."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"[coupling] scheme = {name!r}: expected one of "
                         f"{', '.join(SCHEMES)}") from None
