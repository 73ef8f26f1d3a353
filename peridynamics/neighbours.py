"""Bond families by cell lists on the lattice, periodic minimum image, compact CSR storage.

Storage (8 bytes per bond, each bond stored once):

``indptr`` (N+1,) int64
    bonds owned by particle i are ``indptr[i]:indptr[i+1]``;
``partner`` (K,) int32
    the other particle j of each bond;
``bond`` (K, 4) int8
    the integer lattice offset n = (xi / dx) of the bond from i to j (minimum image) and, in
    column 3, the bond state mu (1 intact, 0 broken; never healed).

|xi|, beta (4.2) and c0 beta follow from |n|^2, so they live in small tables indexed by |n|^2.

Each bond is owned by the particle from which its partner is at most half the particle count
ahead, cyclically: ``(j - i) mod N <= N/2``. The largest such distance is the bandwidth B. The
particle range is cut into chunks of at least B particles (an even number of them, or one), so a
bond owned in chunk c touches only chunks c and c+1: the even chunks and then the odd chunks can
be processed in parallel with no write conflict, in an order that does not depend on the
number of threads (the results are bit-for-bit reproducible).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from .body import Body
from .material import PMBMaterial, lattice_offsets, partial_volume_factor

__all__ = ["BondFamily", "build_bonds"]


@dataclass
class BondFamily:
    """Bonds of a body in CSR form, with the lookup tables indexed by |n|^2."""

    indptr: np.ndarray
    partner: np.ndarray
    bond: np.ndarray
    chunk_start: np.ndarray
    bandwidth: int
    bond_length: np.ndarray  # |xi| by |n|^2 [m]
    inverse_length: np.ndarray  # 1/|xi| by |n|^2 [1/m]
    beta: np.ndarray  # partial-volume factor (4.2) by |n|^2

    @property
    def n_bonds(self) -> int:
        """Number of bonds K (each counted once)."""
        return len(self.partner)

    @property
    def intact(self) -> np.ndarray:
        """Boolean view of the bond states (True = intact)."""
        return self.bond[:, 3] != 0

    @property
    def bytes_per_bond(self) -> float:
        """Memory of the per-bond arrays (and indptr) divided by the number of bonds."""
        nbytes = self.indptr.nbytes + self.partner.nbytes + self.bond.nbytes
        return nbytes / max(self.n_bonds, 1)

    def owner(self) -> np.ndarray:
        """Owning particle i of every bond (expanded from indptr), int64."""
        n = len(self.indptr) - 1
        return np.repeat(np.arange(n, dtype=np.int64), np.diff(self.indptr))


@nb.njit(cache=True)
def _site_map(lattice_index, shape):
    grid = -np.ones((shape[0], shape[1], shape[2]), dtype=np.int64)
    for p in range(lattice_index.shape[0]):
        grid[lattice_index[p, 0], lattice_index[p, 1], lattice_index[p, 2]] = p
    return grid


@nb.njit(cache=True, inline="always")
def _partner(grid, lattice_index, p, o, shape, periodic):
    """Particle at site index(p) + o with the minimum image, -1 if none."""
    q = np.empty(3, dtype=np.int64)
    for a in range(3):
        c = lattice_index[p, a] + o[a]
        if c < 0 or c >= shape[a]:
            if not periodic[a]:
                return -1
            c = c % shape[a]
        q[a] = c
    return grid[q[0], q[1], q[2]]


@nb.njit(cache=True, inline="always")
def _owns(p, j, n):
    d = (j - p) % n
    if 2 * d < n:
        return True
    if 2 * d == n:
        return p < j
    return False


@nb.njit(parallel=True, cache=True)
def _count_bonds(grid, lattice_index, stencil, shape, periodic, count):
    """Cell-list pass 1: number of bonds owned by each particle.

    The cells are the lattice sites themselves (one particle per cell of size dx), so the
    candidates of p are the sites of the stencil |n| < m + 1/2 around it.
    """
    n = lattice_index.shape[0]
    for p in nb.prange(n):
        c = 0
        for s in range(stencil.shape[0]):
            j = _partner(grid, lattice_index, p, stencil[s], shape, periodic)
            if j >= 0 and _owns(p, j, n):
                c += 1
        count[p] = c


@nb.njit(parallel=True, cache=True)
def _fill_bonds(grid, lattice_index, stencil, shape, periodic, indptr, partner, bond, reach):
    """Cell-list pass 2: partners and offsets of each particle's owned bonds."""
    n = lattice_index.shape[0]
    for p in nb.prange(n):
        k = indptr[p]
        r = 0
        for s in range(stencil.shape[0]):
            j = _partner(grid, lattice_index, p, stencil[s], shape, periodic)
            if j >= 0 and _owns(p, j, n):
                partner[k] = j
                bond[k, 0] = stencil[s, 0]
                bond[k, 1] = stencil[s, 1]
                bond[k, 2] = stencil[s, 2]
                bond[k, 3] = 1
                d = (j - p) % n
                r = max(r, d)
                k += 1
        reach[p] = r


def _chunks(n: int, bandwidth: int) -> np.ndarray:
    nchunk = n // max(bandwidth, 1)
    nchunk = 1 if nchunk < 2 else nchunk - nchunk % 2
    return np.linspace(0, n, nchunk + 1).round().astype(np.int64)


def build_bonds(body: Body, material: PMBMaterial) -> BondFamily:
    """Bond family of every particle of ``body`` within the horizon of ``material``.

    Raises
    ------
    ValueError
        If a periodic axis is shorter than 2 m + 1 sites (a bond would see two images) or if
        a particle has no bond at all.
    """
    m = material.horizon_ratio
    for a in range(3):
        if body.periodic[a] and body.shape[a] < 2 * int(np.floor(m + 0.5)) + 1:
            raise ValueError(
                f"periodic axis {'xyz'[a]} has {body.shape[a]} sites: expected at least "
                f"2 floor(m + 1/2) + 1 = {2 * int(np.floor(m + 0.5)) + 1} for horizon ratio m = {m}"
            )
    if body.is_2d and material.dimension == "3d":
        raise ValueError("material.dimension = '3d' but the body has a single z layer")
    if not body.is_2d and material.dimension != "3d":
        raise ValueError(
            f"material.dimension = {material.dimension!r} needs a 2D body (nz = 1, not periodic)"
        )
    stencil = lattice_offsets(m, "3d" if not body.is_2d else "plane_stress")
    shape = np.array(body.shape, dtype=np.int64)
    periodic = np.array(body.periodic, dtype=np.bool_)
    grid = _site_map(body.lattice_index, shape)
    n = body.n_particles
    count = np.zeros(n, dtype=np.int64)
    _count_bonds(grid, body.lattice_index, stencil, shape, periodic, count)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(count, out=indptr[1:])
    k = int(indptr[-1])
    partner = np.empty(k, dtype=np.int32)
    bond = np.empty((k, 4), dtype=np.int8)
    reach = np.zeros(n, dtype=np.int64)
    _fill_bonds(grid, body.lattice_index, stencil, shape, periodic, indptr, partner, bond, reach)
    bandwidth = int(reach.max()) if n else 0

    n2max = int(np.floor((m + 0.5) ** 2)) + 1
    n2 = np.arange(n2max, dtype=np.float64)
    length = material.spacing * np.sqrt(n2)
    inv = np.zeros(n2max)
    inv[1:] = 1.0 / length[1:]
    beta = partial_volume_factor(length, material.horizon, material.spacing)
    beta[0] = 0.0
    return BondFamily(indptr, partner, bond, _chunks(n, bandwidth), bandwidth, length, inv, beta)
