"""Bodies on a regular lattice: boxes, masks, functions; volumes, anchors, periodicity.

A body is a set of particles on the lattice ``origin + dx * (i, j, k)`` with integer lattice
indices inside a box of ``shape = (nx, ny, nz)`` cells. Any of the three axes may be periodic
(the thesis's plate is periodic in x and y). 2D bodies (plane stress/strain) have ``nz = 1``.
Particles are stored in C order of (i, j, k) (x slowest), which keeps bond partners close in
memory.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Body"]


def _shape3(shape: Sequence[int]) -> tuple[int, int, int]:
    s = tuple(int(n) for n in shape)
    if len(s) == 2:
        s = (s[0], s[1], 1)
    if len(s) != 3 or min(s) < 1:
        raise ValueError(f"shape = {shape!r}: expected (nx, ny[, nz]) with every n >= 1")
    return s  # type: ignore[return-value]


@dataclass
class Body:
    """Particles of a lattice body.

    Attributes
    ----------
    lattice_index : ndarray (N, 3) int32
        Integer lattice coordinates (i, j, k) of every particle.
    spacing : float
        Lattice spacing dx [m].
    shape : tuple of int
        Lattice box (nx, ny, nz); periodic axes wrap at these lengths.
    periodic : tuple of bool
        Periodicity of x, y, z.
    anchored : ndarray (N,) bool
        Particles with prescribed motion (default: at rest).
    origin : ndarray (3,)
        Position of lattice index (0, 0, 0) [m].
    volume : ndarray (N,) or None
        Per-particle volume [m^3]; ``None`` until the material sets dx^3 or dx^2 h.
    """

    lattice_index: np.ndarray
    spacing: float
    shape: tuple[int, int, int]
    periodic: tuple[bool, bool, bool] = (False, False, False)
    anchored: np.ndarray | None = None
    origin: np.ndarray | None = None
    volume: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.lattice_index = np.ascontiguousarray(self.lattice_index, dtype=np.int32)
        n = len(self.lattice_index)
        if self.lattice_index.ndim != 2 or self.lattice_index.shape[1] != 3 or n == 0:
            raise ValueError("lattice_index: expected a non-empty (N, 3) integer array")
        if not np.isfinite(self.spacing) or self.spacing <= 0:
            raise ValueError(f"spacing = {self.spacing!r}: expected a positive length in m")
        self.spacing = float(self.spacing)
        self.shape = _shape3(self.shape)
        self.periodic = tuple(bool(p) for p in self.periodic)  # type: ignore[assignment]
        if len(self.periodic) != 3:
            raise ValueError(f"periodic = {self.periodic!r}: expected three booleans (x, y, z)")
        lo, hi = self.lattice_index.min(axis=0), self.lattice_index.max(axis=0)
        if (lo < 0).any() or (hi >= np.array(self.shape)).any():
            raise ValueError("lattice_index: every particle must lie inside the box shape")
        key = np.ravel_multi_index(self.lattice_index.T, self.shape)
        if (np.diff(key) <= 0).any():
            order = np.argsort(key, kind="stable")
            if (np.diff(key[order]) == 0).any():
                raise ValueError("lattice_index: two particles share a lattice site")
            self.lattice_index = self.lattice_index[order]
            if self.anchored is not None:
                self.anchored = np.asarray(self.anchored)[order]
            if self.volume is not None:
                self.volume = np.asarray(self.volume)[order]
        if self.anchored is None:
            self.anchored = np.zeros(n, dtype=bool)
        self.anchored = np.ascontiguousarray(self.anchored, dtype=bool)
        if self.anchored.shape != (n,):
            raise ValueError("anchored: expected one flag per particle")
        self.origin = np.zeros(3) if self.origin is None else np.asarray(self.origin, float)
        if self.volume is not None:
            self.volume = np.ascontiguousarray(self.volume, dtype=np.float64)
            if self.volume.shape != (n,) or (self.volume <= 0).any():
                raise ValueError("volume: expected one positive volume per particle")

    # -- constructors -------------------------------------------------------------------------
    @classmethod
    def box(
        cls,
        shape: Sequence[int],
        spacing: float,
        *,
        periodic: Sequence[bool] = (False, False, False),
        anchored_layers: int = 0,
        origin: Sequence[float] | None = None,
    ) -> Body:
        """A full box of nx x ny x nz particles.

        Parameters
        ----------
        shape : (nx, ny[, nz])
            Particles per axis (nz = 1 or a 2-tuple for a 2D body).
        spacing : float
            dx [m].
        periodic : three booleans
            Periodic axes (x, y, z).
        anchored_layers : int
            The lowest layers along the thickness axis (z in 3D, y in 2D) that are anchored
            (the thesis fixes 2 layers under the plate); they are part of ``shape``.
        origin : three floats
            Position of particle (0, 0, 0) [m].
        """
        mask = np.ones(_shape3(shape), dtype=bool)
        return cls.from_mask(
            mask, spacing, periodic=periodic, anchored_layers=anchored_layers, origin=origin
        )

    @classmethod
    def from_mask(
        cls,
        mask: np.ndarray,
        spacing: float,
        *,
        periodic: Sequence[bool] = (False, False, False),
        anchored_layers: int = 0,
        anchored_mask: np.ndarray | None = None,
        origin: Sequence[float] | None = None,
    ) -> Body:
        """A body of the lattice sites where ``mask`` (shape (nx, ny[, nz])) is true."""
        mask = np.asarray(mask, dtype=bool)
        if mask.ndim == 2:
            mask = mask[:, :, None]
        if mask.ndim != 3:
            raise ValueError("mask: expected a 2D or 3D boolean array")
        idx = np.argwhere(mask).astype(np.int32)
        shape = mask.shape
        anchored = np.zeros(len(idx), dtype=bool)
        if anchored_layers:
            if int(anchored_layers) < 0:
                raise ValueError(f"anchored_layers = {anchored_layers}: expected >= 0")
            axis = 2 if shape[2] > 1 else 1
            anchored |= idx[:, axis] < int(anchored_layers)
        if anchored_mask is not None:
            am = np.asarray(anchored_mask, dtype=bool)
            if am.ndim == 2:
                am = am[:, :, None]
            anchored |= am[idx[:, 0], idx[:, 1], idx[:, 2]]
        return cls(idx, spacing, shape, tuple(periodic), anchored, origin)

    @classmethod
    def from_function(
        cls,
        inside: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        shape: Sequence[int],
        spacing: float,
        *,
        periodic: Sequence[bool] = (False, False, False),
        anchored: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
        origin: Sequence[float] | None = None,
    ) -> Body:
        """A body of the lattice sites whose positions satisfy ``inside(x, y, z)`` [m].

        ``anchored(x, y, z)``, when given, marks the anchored particles the same way.
        """
        shape3 = _shape3(shape)
        org = np.zeros(3) if origin is None else np.asarray(origin, float)
        g = np.meshgrid(*[np.arange(n) for n in shape3], indexing="ij")
        x, y, z = (org[a] + spacing * g[a] for a in range(3))
        mask = np.asarray(inside(x, y, z), dtype=bool)
        am = None if anchored is None else np.asarray(anchored(x, y, z), dtype=bool) & mask
        return cls.from_mask(mask, spacing, periodic=periodic, anchored_mask=am, origin=org)

    # -- geometry -------------------------------------------------------------------------------
    @property
    def n_particles(self) -> int:
        """Number of particles N."""
        return len(self.lattice_index)

    @property
    def is_2d(self) -> bool:
        """True for a single layer in z (plane stress / plane strain bodies)."""
        return self.shape[2] == 1 and not self.periodic[2]

    @property
    def thickness_axis(self) -> int:
        """Axis along which the plate thickness is measured: z (2) in 3D, y (1) in 2D."""
        return 1 if self.is_2d else 2

    @property
    def reference_positions(self) -> np.ndarray:
        """Reference positions X = origin + dx (i, j, k) [m], shape (N, 3)."""
        return self.origin[None, :] + self.spacing * self.lattice_index.astype(np.float64)

    def layer(self, index: int, axis: int | None = None) -> np.ndarray:
        """Boolean mask of the particles in lattice layer ``index`` (negative counts from the top)
        along ``axis`` (default: the thickness axis)."""
        axis = self.thickness_axis if axis is None else axis
        k = self.lattice_index[:, axis]
        if index < 0:
            index = int(k.max()) + 1 + index
        return k == index
