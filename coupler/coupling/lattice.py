"""The plate's solid lattice: how many particles, how far apart, against the fluid's cells.

The fluid has cubic cells of size dx; the plate fills ``C = h_p / dx`` of them through its
thickness. The solid lattice is its own: ``[plate] solid_layers = L`` particles through the
thickness h_p, so the solid spacing is ds = h_p / L and ``[solid] anchored_layers`` more layers
of it lie below the fluid's bottom wall (z < 0). Unset, L = C: the solid lattice is the fluid's
(the matching lattice, one particle per cell). The ratio dx / ds = L / C is then any rational
number >= 1 (the thesis's 12 layers under 5 cells: 2.4 particles per cell).

Why a layer count rather than a spacing: the thesis states its plate as 12 layers, a count
makes the thickness a whole number of spacings by construction, and the ``[solid]`` section is
shared with standalone solid scenes, whose spacing is a ``[lattice]`` key.

The lattice must tile the box: along each periodic axis of the solid (x, and y in 3D) the box
is a whole number of solid spacings, i.e. ``n * L / C`` is an integer for the n cells of that
axis; a plane-strain plate has no solid y. Fluid cells and particle cells both start at 0 on
every axis, so a cell's face and a particle cell's face meet every ``C / gcd(L, C)`` cells.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from peridynamics.schema import SceneError

__all__ = ["PlateLattice", "plate_lattice"]

#: scene values are decimals: a ratio within 1e-9 of an integer is that integer
_WHOLE = 1e-9


@dataclass(frozen=True)
class PlateLattice:
    """The solid lattice of a coupled plate and the fluid cells it lies in (lengths in L0).

    Attributes
    ----------
    dx : float
        The fluid's cell size.
    cells : int
        Fluid cells through the plate's thickness (C).
    layers : int
        Free particle layers through the plate's thickness (L).
    anchored : int
        Anchored particle layers below the plate (solid spacings).
    fluid_columns : tuple of int
        Fluid cells along the solid's periodic axes: (nx,) plane strain, (nx, ny) in 3D.
    plane_strain : bool
        A 2D plate in the solid's x-y plane (fluid x-z, one fluid cell in y).
    """

    dx: float
    cells: int
    layers: int
    anchored: int
    fluid_columns: tuple[int, ...]
    plane_strain: bool

    @property
    def spacing(self) -> float:
        """The solid spacing ds = h_p / L = dx C / L [L0]."""
        return self.dx * self.cells / self.layers if not self.matching else self.dx

    @property
    def ratio(self) -> tuple[int, int]:
        """dx / ds = L / C as the reduced fraction (p, q): p particles per q cells per axis."""
        g = math.gcd(self.layers, self.cells)
        return self.layers // g, self.cells // g

    @property
    def matching(self) -> bool:
        """One particle per fluid cell: the solid lattice is the fluid's."""
        return self.layers == self.cells

    @property
    def particle_columns(self) -> tuple[int, ...]:
        """Particles along the solid's periodic axes (the fluid's cells times p / q)."""
        p, q = self.ratio
        return tuple(n * p // q for n in self.fluid_columns)

    @property
    def shape(self) -> tuple[int, ...]:
        """The body's lattice shape: the periodic axes, then the thickness with the anchored
        layers (plane strain: (nx_s, L + anchored))."""
        return (*self.particle_columns, self.layers + self.anchored)

    def describe(self) -> str:
        """One line: layers, spacing and particles per cell."""
        p, q = self.ratio
        per_cell = f"{p / q:.3g}" if q > 1 else f"{p}"
        return (f"{self.layers} + {self.anchored} layers of {self.spacing:.4g} L0, "
                f"{per_cell} per fluid cell ({' x '.join(map(str, self.shape))})")


def plate_lattice(domain: Mapping[str, Any], plate: Mapping[str, Any],
                  solid: Mapping[str, Any]) -> PlateLattice:
    """The solid lattice of a scene's ``[domain]``, ``[plate]`` and ``[solid]`` sections.

    The plate's height must already be a whole number of fluid cells (the scene checks that
    first).

    Raises
    ------
    SceneError
        One line naming the key: a solid spacing larger than the fluid cell, a box that is not
        a whole number of solid spacings along a periodic axis (with the nearest valid values),
        a horizon wider than the plate.
    """
    dx = domain["lx"] / domain["nx"]
    cells = round(plate["height"] / dx)
    requested = plate.get("solid_layers")
    layers = cells if requested is None else int(requested)
    if layers < cells:
        raise SceneError(
            f"[plate] solid_layers = {layers}: a solid spacing h_p / {layers} = "
            f"{plate['height'] / layers:.6g} L0 is larger than the fluid cell dx = {dx:.6g} "
            f"(the markers need a particle in every cell): expected solid_layers >= {cells}")
    plane_strain = solid["dimension"] == "plane_strain"
    axes = ("x",) if plane_strain else ("x", "y")
    columns = tuple(int(domain[f"n{a}"]) for a in axes)
    lattice = PlateLattice(dx, cells, layers, int(solid["anchored_layers"]), columns,
                           plane_strain)
    p, q = lattice.ratio
    for axis, n in zip(axes, columns, strict=True):
        if (n * p) % q:
            raise SceneError(_untiled_box(axis, domain, n, lattice))
    horizon = solid["horizon_ratio"] * lattice.spacing
    if horizon > plate["height"] * (1 + _WHOLE):
        raise SceneError(
            f"[solid] horizon_ratio = {solid['horizon_ratio']:g}: the horizon "
            f"{solid['horizon_ratio']:g} x {lattice.spacing:.6g} = {horizon:.6g} L0 is wider "
            f"than the plate ([plate] height = {plate['height']:g}, {layers} layers): expected "
            f"horizon_ratio <= {layers} or [plate] solid_layers >= "
            f"{math.ceil(solid['horizon_ratio'] * cells - _WHOLE)}")
    return lattice


def _untiled_box(axis: str, domain: Mapping[str, Any], n: int, lattice: PlateLattice) -> str:
    """The message for a periodic axis that is not a whole number of solid spacings."""
    q = lattice.ratio[1]
    dx, cells, layers = lattice.dx, lattice.cells, lattice.layers
    lower, upper = max(q, n // q * q), (n // q + 1) * q  # whole in cells and in spacings
    # solid_layers that tile every periodic axis: multiples of the cells / gcd(cells, n)
    period = math.lcm(*(cells // math.gcd(cells, m) for m in lattice.fluid_columns))
    below, above = layers // period * period, (layers // period + 1) * period
    alternatives = [v for v in (below, above) if v >= cells and v != layers]
    return (f"[domain] l{axis} = {domain[f'l{axis}']:g} is {n * layers / cells:.6g} solid "
            f"spacings of {lattice.spacing:.6g} L0 ([plate] height / solid_layers = "
            f"{cells * dx:g} / {layers}): expected a whole number; nearest l{axis} whole in "
            f"both fluid cells and solid spacings: {lower * dx:.6g} or {upper * dx:.6g} "
            f"(n{axis} = {lower} or {upper})"
            + (f", or [plate] solid_layers = {' or '.join(map(str, alternatives))}"
               if alternatives else ""))
