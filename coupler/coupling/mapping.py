"""The exchange between the fluid's markers and the solid's particles on non-matching lattices.

The markers stay on the fluid's lattice: one per fluid cell of the plate (the Roma kernel wants
about one marker per cell, each of volume dx^3). The particles lie on the solid's own, finer
lattice (:mod:`coupler.coupling.lattice`, dx / ds = p / q >= 1). The two meet through one
matrix of weights W (markers x particles), used both ways:

- consistent (solid -> fluid): a marker's position and velocity are the weighted means of the
  particles', ``X_m = sum_p W_mp x_p``, ``V_m = sum_p W_mp v_p``;
- conservative (fluid -> solid): a particle's force is its share of the markers' forces,
  ``F_p = sum_m W_mp F_m`` (its load b_p = F_p / V_p).

The weights are overlaps: W_mp is the fraction of marker m's cell that particle p's cell (the
cube of side ds around its rest position) covers, ``W_mp >= 0``, ``sum_p W_mp = 1``. Then

- a rigid translation or a uniform velocity of the particles is reproduced exactly at every
  marker (the rows sum to 1), a rotation too (it is linear in x), and a linear displacement
  field exactly at the marker's rest position ``sum_p W_mp x_p^0``, which lies within
  ds^2 / (4 dx) of the cell's centre (exactly on it for a whole ratio): second order in ds;
- the total force is conserved, ``sum_p F_p = sum_m F_m sum_p W_mp = sum_m F_m``, and so is
  the torque about any point c, ``sum_p (x_p - c) x F_p = sum_m (X_m - c) x F_m``, because the
  marker sits at ``X_m = sum_p W_mp x_p``: both to round-off, whatever the weights' values;
- every particle of the plate takes part (its cell overlaps at least one marker's cell), so
  a uniform traction loads the surface layers evenly, not a subset of them.

Overlaps are exact rationals: along an axis, cell i spans [i p, (i + 1) p] and particle j spans
[j q, (j + 1) q] in units of ds / q, so W's entries are integers over p per axis. On the
matching lattice (p = q = 1) W is the identity and the markers, velocities and loads are the
particles' own, bit for bit.

Erosion. The weights run over the intact particles only: W restricted to them and each row
divided by its new sum, so a marker whose cell has lost some particles sits at the centroid of
what is left and follows the surface the fluid sees down. A fluid cell is solid while it holds
an intact particle (one whose rest position lies in the cell); the markers that force the flow
are, per fluid column, the ``marker_layers`` solid cells nearest the surface (0: all of them),
as the matching plate counts particles. A marker whose cell holds no intact particle, or over
a column eroded through, switches off; the fluid gives an inactive marker no force, and only
the active markers' forces go back to the particles.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from coupler.coupling.lattice import PlateLattice

__all__ = ["MarkerMapping", "cell_of_particles", "cell_overlaps"]


def cell_overlaps(cells: int, p: int, q: int) -> sp.csr_matrix:
    """(cells, cells p / q) fractions of each cell of one axis covered by each particle's
    cell, for p particles per q cells; every row sums to 1 (exact rationals over p)."""
    particles = cells * p // q
    rows, cols, values = [], [], []
    for i in range(cells):
        lo, hi = i * p, (i + 1) * p  # in units of ds / q
        for j in range(lo // q, min(-(-hi // q), particles)):
            overlap = min(hi, (j + 1) * q) - max(lo, j * q)
            if overlap > 0:
                rows.append(i)
                cols.append(j)
                values.append(overlap / p)
    return sp.csr_matrix((values, (rows, cols)), shape=(cells, particles))


def cell_of_particles(cells: int, p: int, q: int) -> sp.csr_matrix:
    """(cells, cells p / q) ones where particle j's rest position lies in cell i: the cell
    that holds it, floor((j + 1/2) q / p) (a particle on a face goes to the upper cell)."""
    particles = cells * p // q
    j = np.arange(particles)
    return sp.csr_matrix((np.ones(particles), ((2 * j + 1) * q // (2 * p), j)),
                         shape=(cells, particles))


def _kron(axes: list[sp.csr_matrix]) -> sp.csr_matrix:
    """The weights of the lattice from those of its axes (C order: the last axis fastest)."""
    out = axes[0]
    for a in axes[1:]:
        out = sp.kron(out, a, format="csr")
    return sp.csr_matrix(out)


class MarkerMapping:
    """The weights between a plate's markers (fluid cells) and its particles.

    Parameters
    ----------
    lattice
        The plate's solid lattice and fluid cells.

    Markers are the fluid cells of the plate in lattice order (the thickness axis fastest);
    particles are the body's, anchored ones included (they get no weight: their cells lie
    below the plate).
    """

    def __init__(self, lattice: PlateLattice) -> None:
        p, q = lattice.ratio
        self.lattice = lattice
        self.columns = int(np.prod(lattice.fluid_columns))
        thickness = [cell_overlaps(lattice.cells, p, q), cell_of_particles(lattice.cells, p, q)]
        anchored = sp.csr_matrix((lattice.cells, lattice.anchored))
        thickness = [sp.hstack([anchored, t], format="csr") for t in thickness]
        along = [[cell_overlaps(n, p, q) for n in lattice.fluid_columns],
                 [cell_of_particles(n, p, q) for n in lattice.fluid_columns]]
        #: overlap weights at rest, (markers, particles)
        self.weights = _kron([*along[0], thickness[0]])
        #: 1 where a marker's cell holds a particle's rest position
        self.holds = _kron([*along[1], thickness[1]])
        self.n_markers, self.n_particles = self.weights.shape
        #: V_marker / V_particle: (p/q)^3, or (p/q)^2 for a plane-strain plate, whose markers
        #: and particles share the out-of-plane thickness dx
        self.volume_ratio = (p / q) ** (2 if lattice.plane_strain else 3)
        self._eroded: np.ndarray | None = None
        self._intact_weights = self.weights
        #: the active markers per (layers, interior_from) for ``_active_eroded``, kept until
        #: ``eroded`` changes (a held interior asks for two selections every window)
        self._active: dict[tuple[int | None, int], np.ndarray] = {}
        self._active_eroded: np.ndarray | None = None

    def intact_weights(self, eroded: np.ndarray) -> sp.csr_matrix:
        """W over the intact particles, each row summing to 1; a marker whose cell no intact
        particle overlaps keeps its rest weights (it is off, and follows the eroded particles
        as the matching plate's markers do). Kept until ``eroded`` changes."""
        if self._eroded is None or not np.array_equal(eroded, self._eroded):
            intact = ~np.asarray(eroded, bool)
            w = sp.csr_matrix(self.weights.multiply(intact.astype(float)[None, :]))
            total = np.asarray(w.sum(axis=1)).ravel()
            empty = total <= 0
            if empty.any():
                keep = sp.diags(empty.astype(float)) @ self.weights
                w = sp.csr_matrix(w + keep)
                total[empty] = 1.0
            self._intact_weights = sp.csr_matrix(sp.diags(1.0 / total) @ w)
            self._eroded = ~intact
        return self._intact_weights

    def solid_cells(self, eroded: np.ndarray) -> np.ndarray:
        """Per marker, whether its cell holds an intact particle."""
        intact = (~np.asarray(eroded, bool)).astype(float)
        return (self.holds @ intact) > 0

    def active(self, eroded: np.ndarray, layers: int | None, interior_from: int = 0) -> np.ndarray:
        """The markers that force the flow: per fluid column the ``layers`` solid cells nearest
        the surface (None: every solid cell) and, with ``interior_from`` > 0, every solid cell
        with at least that many solid cells above it (the held interior); the others, and cells
        that hold no intact particle, are off."""
        if self._active_eroded is None or not np.array_equal(eroded, self._active_eroded):
            self._active, self._active_eroded = {}, np.array(eroded, bool)
        kept = self._active.get((layers, interior_from))
        if kept is not None:
            return kept.copy()  # most windows erode nothing
        solid = self.solid_cells(eroded)
        if layers is None:
            active = solid
        else:
            column = solid.reshape(self.columns, self.lattice.cells)
            above = np.flip(np.cumsum(np.flip(column, axis=-1), axis=-1), axis=-1) - column
            chosen = above < layers
            if interior_from > 0:
                chosen |= above >= interior_from
            active = (column & chosen).ravel()
        self._active[(layers, interior_from)] = active
        return active.copy()

    def to_markers(self, values: np.ndarray, eroded: np.ndarray) -> np.ndarray:
        """Per-particle vectors (positions, velocities; ``(n_particles, 3)``) at the markers:
        ``sum_p W_mp v_p`` over the intact particles."""
        return np.asarray(self.intact_weights(eroded) @ values)

    def to_particles(self, marker_values: np.ndarray, eroded: np.ndarray,
                     active: np.ndarray) -> np.ndarray:
        """The active markers' forces ``(n_markers, 3)`` shared out to the particles,
        ``F_p = sum_m W_mp F_m`` (the transpose of :meth:`to_markers`)."""
        f = np.where(np.asarray(active, bool)[:, None], marker_values, 0.0)
        return np.asarray(self.intact_weights(eroded).T @ f)

    def loaded(self, active: np.ndarray, eroded: np.ndarray) -> np.ndarray:
        """Indices of the particles that the active markers load."""
        share = self.intact_weights(eroded).T @ np.asarray(active, bool).astype(float)
        return np.flatnonzero(share > 0)
