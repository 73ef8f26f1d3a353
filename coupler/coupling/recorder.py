"""What the coupler writes to ``history.h5``: the run's static part and one row per window.

Each window's row: times, the fluid's total force (non-dimensional and [N]) and the total load
the solid received, eroded particles and broken bonds so far, the no-slip residual, the wall
times; the loads and displacements of the plate's top layer; the damage of every particle; the
bonds that broke in the window; the particles that detached (reached damage 1), where, and the
load on them; per column the particle the fluid sees and its load (a non-matching plate: the top
layer's and the exposed particle's loads are their column's, summed through the thickness, so
that b ds is the traction there as on a matching plate). The static part records the
solid lattice (its spacing and shape, which a non-matching plate sets apart from the fluid's
cell). The layout is :mod:`coupler.coupling.history`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupler.coupling.history import TIMING, History
from coupler.coupling.plate import Plate
from coupler.exchange.protocol import Forces, State
from coupler.scene import Scene

__all__ = ["WindowRecorder", "surface_particles"]


def surface_particles(plate: Plate) -> np.ndarray:
    """Indices of the plate's top layer at rest (the history keeps their loads)."""
    ref = plate.body.reference_positions
    axis = 1 if plate.plane_strain else 2
    return np.flatnonzero(np.isclose(ref[:, axis], ref[:, axis].max()))


class WindowRecorder:
    """The history of a coupled run, a row per window.

    Parameters
    ----------
    case
        The case folder (``history.h5`` is written there).
    scene, plate
        The case's scene and plate (the static part of the history).
    restart_window
        A restart's checkpoint window: the history is cut back to it.
    """

    def __init__(self, case: Path, scene: Scene, plate: Plate,
                 restart_window: int | None = None) -> None:
        self.plate = plate
        self.surface = surface_particles(plate)
        self._exposed: tuple[np.ndarray, np.ndarray] | None = None  # (eroded, exposed index)
        body, scaling = plate.body, plate.scaling
        self._surface_reference = body.reference_positions[self.surface]
        static = {
            "arrays": {
                "reference_positions": (body.reference_positions, "m",
                                        "particle positions at rest"),
                "anchored": (body.anchored, "", "fixed particles (4.17)"),
                "surface": (self.surface, "", "indices of the top-layer particles"),
            },
            "attrs": {"scene": scene.values, "L0": scaling.length, "U0": scaling.velocity,
                      "rho_f": scaling.fluid_density, "T0": scaling.time, "dx": plate.dx,
                      "solid_spacing": plate.spacing,
                      "solid_shape": np.asarray(body.shape[:2] if plate.plane_strain
                                                else body.shape, dtype=np.int64)},
            "n_surface": len(self.surface), "n_particles": body.n_particles,
        }
        self.history = History(case / "history.h5", static, truncate_to=restart_window)
        # a continued history holds the count so far
        self.bonds_broken = (int(self.history.h5["windows/bonds_broken"][-1])
                             if self.history.windows else 0)

    def append(self, window: int, forces: Forces, loads: np.ndarray, state: State,
               previous: State, coupled: bool, timing: np.ndarray) -> np.ndarray:
        """Write the row of ``window``; returns the particles that detached in it."""
        plate, scaling, top = self.plate, self.plate.scaling, self.surface
        new = np.flatnonzero(state.eroded & ~previous.eroded)
        detach = np.column_stack([np.full(len(new), window), np.full(len(new), state.time),
                                  new, state.positions[new], loads[new]]) if len(new) else \
            np.zeros((0, 9))
        broken = np.column_stack([np.full(len(state.broken), window), state.broken,
                                  state.broken_vector]) if len(state.broken) else np.zeros((0, 6))
        self.bonds_broken += len(state.broken)
        # sum b_i V_i (every particle of a plate has the same volume)
        solid_load = plate.to_fluid_axes(loads.sum(axis=0, keepdims=True)
                                         * plate.material.particle_volume)[0]
        column = self._column_loads(loads) if not plate.matching else None
        self.history.append(
            {"index": window, "time": forces.time,
             "time_s": scaling.time_to_solid(forces.time),
             "duration": forces.window_duration, "steps": forces.steps, "coupled": int(coupled),
             "force": forces.total, "force_n": scaling.force_to_newton(forces.total),
             "solid_load_n": solid_load,
             "eroded": int(state.eroded.sum()), "bonds_broken": self.bonds_broken,
             "residual": forces.residual, "timing": timing},
            column if column is not None else loads[top],
            state.positions[top] - self._surface_reference,
            state.damage, broken, detach, exposed=self._exposed_loads(loads, state.eroded, column))
        return new

    def _column_loads(self, loads: np.ndarray) -> np.ndarray:
        """Per column of the solid lattice, its particles' loads summed through the thickness.

        A non-matching plate's surface cell shares its marker's force out over the particles
        it overlaps, about dx / ds layers deep; the column's sum is the load that one particle
        carries on a matching plate, so b ds stays the column's traction (5.7) for the readers.
        """
        body = self.plate.body
        thickness = (body.shape if not self.plate.plane_strain else body.shape[:2])[-1]
        # einsum: numpy's sum over the short middle axis is 5x slower here
        return np.einsum("ckj->cj", loads.reshape(-1, thickness, 3))

    def _exposed_loads(self, loads: np.ndarray, eroded: np.ndarray,
                       column: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Per column the particle the fluid sees and its load (zero where eroded through; a
        non-matching plate: the column's load ``column``, :meth:`_column_loads`)."""
        if self._exposed is None or not np.array_equal(eroded, self._exposed[0]):
            # recomputed only when particles eroded: most windows erode none
            self._exposed = (np.array(eroded, bool), self.plate.exposed_particles(eroded))
        index = self._exposed[1]
        seen = loads[np.maximum(index, 0)] if column is None else column
        return index, np.where((index >= 0)[:, None], seen, 0.0)

    def add_coupler_time(self, seconds: float) -> None:
        """Add ``seconds`` to the last row's coupler time (the row's own writing)."""
        self.history.add_to_last_timing(TIMING.coupler, seconds)

    def close(self) -> None:
        self.history.close()
