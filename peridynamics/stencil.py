"""Bond forces in stencil form: the regular lattice's bonds as fixed index offsets, vectorised.

Every bond of a lattice body joins two sites a lattice offset n apart (xi = n dx), and its family
is the same set of offsets at every site. ``StencilBonds`` keeps the bond states per (offset,
site) instead of per CSR entry, so that the bond pass becomes, for each offset and each row of
sites along x, one contiguous loop that the compiler vectorises (SIMD: no gather, no scatter,
no branch):

- each bond is visited once, from the site i for which n is in the half stencil H (the offsets
  whose last non-zero component along the slab axis, z in 3D and y in 2D, is positive, or
  (0, 0, n_x > 0)); its force goes to i and, with the opposite sign, to its partner j = i + n;
- the particle arrays are copied into a padded box (a halo of max |n_a| sites on every axis;
  on a periodic axis the halo holds the images), so j is always i plus one fixed index offset.
  A force landing in a periodic halo is folded back onto its image after the pass;
- the pass runs over slabs of rows along the slab axis, at least max |n| thick: a slab writes
  only to itself and to the next slab, so the even slabs and then the odd ones run in parallel
  with no write conflict, and every sum is in a fixed order (bit-for-bit the same for any
  thread count);
- a bond that breaks is marked 2 in its row's pass and counted; a serial pass afterwards turns
  the 2s into 0s and lists them, and ``Solid`` copies them to the CSR states (``BondFamily``
  stays the record of the bonds for damage output, restart files and the coupler) and
  recomputes the intact family volume of the particles they touch, nothing else.

The arithmetic is that of ``kernels.bond_forces`` (3.4-3.6, tension-only breaking, no healing):
same forces to round-off (another summation order), same breaks.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .body import Body
from .material import lattice_offsets
from .neighbours import BondFamily

__all__ = ["StencilBonds"]

# FMA contraction only, as in ``kernels``: sums in a fixed order, NaN and inf keep their meaning
_FASTMATH = {"contract"}


def half_stencil(horizon_ratio: float, two_d: bool) -> np.ndarray:
    """Offsets n of H: one of n and -n for every offset of the family, (nH, 3) int64."""
    full = lattice_offsets(horizon_ratio, "plane_stress" if two_d else "3d")
    z, y, x = full[:, 2], full[:, 1], full[:, 0]
    keep = (z > 0) | ((z == 0) & (y > 0)) | ((z == 0) & (y == 0) & (x > 0))
    return full[keep]


class StencilBonds:
    """The bond pass of a lattice body in stencil form (see the module doc).

    Parameters
    ----------
    body : Body
        The lattice body (its box ``shape``, ``periodic`` axes, ``lattice_index``).
    bonds : BondFamily
        The CSR bonds of the same body and material (their states are read once here and
        written back when bonds break).
    horizon_ratio : float
        m = delta / dx of the material.
    spacing : float
        dx [m].
    cbeta : ndarray
        c0 beta by |n|^2 [N/m^6].
    volume : ndarray (N,)
        Particle volumes [m^3].
    """

    def __init__(self, body: Body, bonds: BondFamily, horizon_ratio: float, spacing: float,
                 cbeta: np.ndarray, volume: np.ndarray) -> None:
        self.shape = np.array(body.shape, dtype=np.int64)
        self.periodic = np.array(body.periodic, dtype=np.bool_)
        two_d = body.is_2d
        self.offsets = half_stencil(horizon_ratio, two_d)
        self.halo = np.abs(self.offsets).max(axis=0).astype(np.int64)
        self.padded = self.shape + 2 * self.halo
        nx, ny, nz = (int(n) for n in self.shape)
        px, py, _ = (int(n) for n in self.padded)
        hx, hy, hz = (int(n) for n in self.halo)
        o = self.offsets
        self.index_offset = o[:, 0] + px * (o[:, 1] + py * o[:, 2])
        n2 = (o * o).sum(axis=1)
        self.lattice_vector = o * float(spacing)
        self.cbeta = np.ascontiguousarray(cbeta[n2])
        self.inverse_length = np.ascontiguousarray(bonds.inverse_length[n2])
        self.bond_length = np.ascontiguousarray(bonds.bond_length[n2])
        self.beta = np.ascontiguousarray(bonds.beta[n2])
        li = body.lattice_index.astype(np.int64)
        self.site = li[:, 0] + nx * (li[:, 1] + ny * li[:, 2])  # box index of each particle
        self.padded_site = (li[:, 0] + hx) + px * ((li[:, 1] + hy) + py * (li[:, 2] + hz))
        n_sites = nx * ny * nz
        self.particle_at = np.full(n_sites, -1, dtype=np.int64)
        self.particle_at[self.site] = np.arange(len(li))
        # slabs along the slab axis (z in 3D, y in 2D), each at least max |n_a| thick
        axis = 1 if two_d else 2
        thick = max(int(self.halo[axis]), 1)
        count = max(int(self.shape[axis]) // thick, 1)
        self.slab_axis = axis
        self.slab_start = np.array([k * thick for k in range(count)] + [int(self.shape[axis])],
                                   dtype=np.int64)
        self.csr_index = _csr_map(bonds, li, self.shape, self.offsets, self.site)
        self.state = np.zeros(len(o) * n_sites, dtype=np.uint8)
        #: counts the changes of ``state`` (a reader of the states knows when to read anew)
        self.version = 0
        self.read_states(bonds)
        size = int(np.prod(self.padded))
        self._u = np.zeros((3, size))
        self._v = np.zeros((3, size))
        self._force = np.zeros((3, size))
        self._vsum = np.zeros((3, size))
        self._energy = np.zeros(size)
        self._breaks = np.zeros((ny * nz, len(o)), dtype=np.int32)
        self.volume = np.zeros(size)
        self.set_volume(volume)
        self.broken_csr = np.zeros(0, dtype=np.int64)
        self.touched = np.zeros(0, dtype=np.int64)

    # -- state --------------------------------------------------------------------------------
    def read_states(self, bonds: BondFamily) -> None:
        """Take the bond states from the CSR bonds (after a restart file set them)."""
        self.state[:] = 0
        have = self.csr_index >= 0
        self.state[have] = bonds.bond[self.csr_index[have], 3] != 0
        self.version += 1

    def set_volume(self, volume: np.ndarray) -> None:
        """Particle volumes into the padded box (images in the periodic halos)."""
        self.volume[:] = 0.0
        self.volume[self.padded_site] = volume
        _fill_halo(self.volume[None, :], self.shape, self.halo, self.periodic)

    # -- the pass -----------------------------------------------------------------------------
    def bond_forces(self, u, v, critical_stretch, force, vsum, with_velocity_sum):
        """Force density ``force`` (N, 3) [N/m^3] and, with ``with_velocity_sum``, ``vsum``.

        Breaks the bonds stretched beyond ``critical_stretch``. Returns (strain energy [J],
        energy released by the bonds that broke [J], number of bonds that broke). The CSR
        indices of the broken bonds are left in ``broken_csr``, the particles they join in
        ``touched``.
        """
        _to_padded(u, self.padded_site, self._u)
        _fill_halo(self._u, self.shape, self.halo, self.periodic)
        if with_velocity_sum:
            _to_padded(v, self.padded_site, self._v)
            _fill_halo(self._v, self.shape, self.halo, self.periodic)
        _stencil_pass(self._u, self._v, self.volume, self.state, self.index_offset,
                      self.lattice_vector, self.cbeta, self.inverse_length, self.bond_length,
                      self.beta, self.shape, self.halo, self.padded, self.slab_axis,
                      self.slab_start, float(critical_stretch), bool(with_velocity_sum),
                      self._force, self._vsum, self._energy, self._breaks)
        _fold_halo(self._force, self.shape, self.halo, self.periodic)
        _from_padded(self._force, self.padded_site, force)
        if with_velocity_sum:
            _fold_halo(self._vsum, self.shape, self.halo, self.periodic)
            _from_padded(self._vsum, self.padded_site, vsum)
        n_new = int(self._breaks.sum())
        released = 0.0
        if n_new:
            self.version += 1
            rows, dirs = np.nonzero(self._breaks)
            sites = np.empty(n_new, dtype=np.int64)
            d_of = np.empty(n_new, dtype=np.int64)
            released = _list_breaks(
                self.state, rows.astype(np.int64), dirs.astype(np.int64), int(self.shape[0]),
                int(self.shape[1]), self.halo, self.padded, self._u, self.volume,
                self.index_offset, self.lattice_vector, self.cbeta, self.inverse_length,
                self.bond_length, sites, d_of)
            self.broken_csr = self.csr_index[d_of * len(self.particle_at) + sites]
            partner = _partner_sites(sites, self.offsets[d_of], self.shape, self.periodic)
            self.touched = np.unique(np.concatenate([self.particle_at[sites],
                                                     self.particle_at[partner]]))
        else:
            self.broken_csr = self.broken_csr[:0]
            self.touched = self.touched[:0]
        return float(self._energy.sum()), released, n_new

    def intact_volume(self, particles: np.ndarray, out: np.ndarray) -> None:
        """out[p] = sum of beta V_j over the intact bonds of each of ``particles`` [m^3]."""
        _intact_volume(np.ascontiguousarray(particles, dtype=np.int64), self.site, self.state,
                       self.offsets, self.beta, self.shape, self.periodic, self.particle_at,
                       self.volume, self.padded_site, out)


def _csr_map(bonds: BondFamily, li: np.ndarray, shape: np.ndarray, offsets: np.ndarray,
             site: np.ndarray) -> np.ndarray:
    """For each (offset d of H, site g): the CSR index of that bond, -1 where there is none."""
    n_sites = int(np.prod(shape))
    k = np.abs(offsets).max()
    width = 2 * k + 1
    lookup = np.full(width ** 3, -1, dtype=np.int64)
    key = lambda n: (n[:, 0] + k) + width * ((n[:, 1] + k) + width * (n[:, 2] + k))
    lookup[key(offsets)] = np.arange(len(offsets))
    owner = bonds.owner()
    n = bonds.bond[:, :3].astype(np.int64)
    d = lookup[key(n)]
    forward = d >= 0
    d_back = lookup[key(-n)]
    d = np.where(forward, d, d_back)
    if (d < 0).any():
        raise ValueError("a bond's lattice offset is not in the half stencil of its family")
    from_site = np.where(forward, site[owner], site[bonds.partner])
    kind = np.int32 if bonds.n_bonds < 2**31 - 1 else np.int64
    out = np.full(len(offsets) * n_sites, -1, dtype=kind)
    out[d * n_sites + from_site] = np.arange(bonds.n_bonds, dtype=kind)
    return out


@nb.njit(parallel=True, cache=True)
def _to_padded(a, padded_site, out):
    for p in nb.prange(a.shape[0]):
        s = padded_site[p]
        out[0, s] = a[p, 0]
        out[1, s] = a[p, 1]
        out[2, s] = a[p, 2]


@nb.njit(parallel=True, cache=True)
def _from_padded(a, padded_site, out):
    for p in nb.prange(out.shape[0]):
        s = padded_site[p]
        out[p, 0] = a[0, s]
        out[p, 1] = a[1, s]
        out[p, 2] = a[2, s]


@nb.njit(cache=True)
def _fill_halo(a, shape, halo, periodic):
    """Copy the images into the halos of the periodic axes, x then y then z (corners too)."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    hx, hy, hz = halo[0], halo[1], halo[2]
    px, py = nx + 2 * hx, ny + 2 * hy
    for c in range(a.shape[0]):
        if periodic[0]:
            for z in range(hz, hz + nz):
                for y in range(hy, hy + ny):
                    row = px * (y + py * z)
                    for x in range(hx):
                        a[c, row + x] = a[c, row + x + nx]
                        a[c, row + nx + hx + x] = a[c, row + hx + x]
        if periodic[1]:
            for z in range(hz, hz + nz):
                for y in range(hy):
                    lo = px * (y + py * z)
                    hi = px * (y + ny + hy + py * z)
                    for x in range(px):
                        a[c, lo + x] = a[c, lo + x + px * ny]
                        a[c, hi + x] = a[c, hi + x - px * ny]
        if periodic[2]:
            plane = px * py
            for z in range(hz):
                for s in range(plane):
                    a[c, s + plane * z] = a[c, s + plane * (z + nz)]
                    a[c, s + plane * (z + nz + hz)] = a[c, s + plane * (z + hz)]


@nb.njit(cache=True)
def _fold_halo(a, shape, halo, periodic):
    """Add what landed in the halos of the periodic axes onto their images (x, then y, then z).

    The halos themselves keep their values (the next pass zeroes the whole box); what lands in
    the halo of a non-periodic axis is zero (no bond reaches there)."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    hx, hy, hz = halo[0], halo[1], halo[2]
    px, py, pz = nx + 2 * hx, ny + 2 * hy, nz + 2 * hz
    for c in range(a.shape[0]):
        if periodic[0]:
            for z in range(pz):
                for y in range(py):
                    row = px * (y + py * z)
                    for x in range(hx):
                        a[c, row + x + nx] += a[c, row + x]
                        a[c, row + hx + x] += a[c, row + nx + hx + x]
        if periodic[1]:
            for z in range(pz):
                for y in range(hy):
                    lo = px * (y + py * z)
                    hi = px * (y + ny + hy + py * z)
                    for x in range(hx, hx + nx):
                        a[c, lo + x + px * ny] += a[c, lo + x]
                        a[c, hi + x - px * ny] += a[c, hi + x]
        if periodic[2]:
            plane = px * py
            for z in range(hz):
                for y in range(hy, hy + ny):
                    for x in range(hx, hx + nx):
                        s = x + px * y
                        a[c, s + plane * (z + nz)] += a[c, s + plane * z]
                        a[c, s + plane * (z + hz)] += a[c, s + plane * (z + nz + hz)]


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _row_bonds(u, vol, state, i0, j0, f0, nx, ox, oy, oz, cb, il, ln, s0, force, tj, energy):
    """One offset over one row: stretches, breaks, the force on i, that on j kept in ``tj``.

    g = c0 beta s / |y| (3.4-3.6; 0 unless intact) gives g V_j y on i (added to ``force``) and
    -g V_i y on j (``tj``, added by ``_row_partner``); the bond energy c0 beta s^2 |xi| V_i V_j
    / 2 goes to ``energy`` at i. A bond that breaks is marked 2; returns their number (a NaN
    stretch breaks nothing and spreads, as in the CSR pass, so the stability check sees it).
    Unsigned indices: no wrap-around checks, so the loop vectorises.
    """
    nbk = 0
    for xs in range(nx):
        x = np.uint64(xs)
        i = np.uint64(i0) + x
        j = np.uint64(j0) + x
        f = np.uint64(f0) + x
        yx = ox + (u[0, j] - u[0, i])
        yy = oy + (u[1, j] - u[1, i])
        yz = oz + (u[2, j] - u[2, i])
        ly = np.sqrt(yx * yx + yy * yy + yz * yz)
        s = ly * il - 1.0  # stretch (3.5)
        intact = state[f] == 1
        brk = intact & (s > s0)
        if brk:
            state[f] = 2
        nbk += np.int64(brk)
        g = cb * s / ly if intact & ~brk else 0.0
        vi = vol[i]
        vj = vol[j]
        gi = g * vj
        gj = g * vi
        force[0, i] += gi * yx
        force[1, i] += gi * yy
        force[2, i] += gi * yz
        tj[0, x] = gj * yx
        tj[1, x] = gj * yy
        tj[2, x] = gj * yz
        energy[i] += 0.5 * gi * s * ly * ln * vi
    return nbk


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _row_partner(tj, j0, nx, force):
    """force[:, j0 + x] -= tj[:, x]: the row's bond forces on their partners."""
    for xs in range(nx):
        x = np.uint64(xs)
        j = np.uint64(j0) + x
        force[0, j] -= tj[0, x]
        force[1, j] -= tj[1, x]
        force[2, j] -= tj[2, x]


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _row_velocity(v, vol, state, i0, j0, f0, nx, beta, vsum, tv):
    """Velocity sums of the bonds intact after the pass (4.7): vsum_i += beta V_j v_j, and
    beta V_i v_i for j kept in ``tv`` (a loop of its own: with the force's arrays too, the
    compiler would no longer vectorise it)."""
    for xs in range(nx):
        x = np.uint64(xs)
        i = np.uint64(i0) + x
        j = np.uint64(j0) + x
        w = beta if state[np.uint64(f0) + x] == 1 else 0.0
        wj = w * vol[j]
        wi = w * vol[i]
        vsum[0, i] += wj * v[0, j]
        vsum[1, i] += wj * v[1, j]
        vsum[2, i] += wj * v[2, j]
        tv[0, x] = wi * v[0, i]
        tv[1, x] = wi * v[1, i]
        tv[2, x] = wi * v[2, i]


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _row_partner_velocity(tv, j0, nx, vsum):
    """vsum[:, j0 + x] += tv[:, x]."""
    for xs in range(nx):
        x = np.uint64(xs)
        j = np.uint64(j0) + x
        vsum[0, j] += tv[0, x]
        vsum[1, j] += tv[1, x]
        vsum[2, j] += tv[2, x]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def _stencil_pass(u, v, vol, state, index_offset, lattice_vector, cbeta, inv_len, bond_len, beta,
                  shape, halo, padded, slab_axis, slab_start, s0, with_velocity_sum, force, vsum,
                  energy, breaks):
    nx, ny, nz = shape[0], shape[1], shape[2]
    px, py = padded[0], padded[1]
    n_sites = nx * ny * nz
    ndir = index_offset.shape[0]
    for k in nb.prange(force.shape[1]):
        force[0, k] = 0.0
        force[1, k] = 0.0
        force[2, k] = 0.0
        energy[k] = 0.0
        if with_velocity_sum:
            vsum[0, k] = 0.0
            vsum[1, k] = 0.0
            vsum[2, k] = 0.0
    nslab = slab_start.shape[0] - 1
    for phase in range(2):
        for h in nb.prange((nslab - phase + 1) // 2):
            slab = phase + 2 * h
            tj = np.empty((3, nx))
            tv = np.empty((3, nx))
            # rows (y, z) of the slab
            if slab_axis == 2:
                r_lo, r_hi = slab_start[slab] * ny, slab_start[slab + 1] * ny
            else:
                r_lo, r_hi = slab_start[slab], slab_start[slab + 1]
            for r in range(r_lo, r_hi):
                y = r % ny
                z = r // ny
                i0 = halo[0] + px * ((y + halo[1]) + py * (z + halo[2]))
                for d in range(ndir):
                    j0 = i0 + index_offset[d]
                    f0 = d * n_sites + nx * r
                    ox, oy, oz = lattice_vector[d, 0], lattice_vector[d, 1], lattice_vector[d, 2]
                    breaks[r, d] = _row_bonds(
                        u, vol, state, i0, j0, f0, nx, ox, oy, oz, cbeta[d], inv_len[d],
                        bond_len[d], s0, force, tj, energy)
                    _row_partner(tj, j0, nx, force)
                    if with_velocity_sum:
                        _row_velocity(v, vol, state, i0, j0, f0, nx, beta[d], vsum, tv)
                        _row_partner_velocity(tv, j0, nx, vsum)


@nb.njit(cache=True, error_model="numpy")
def _list_breaks(state, rows, dirs, nx, ny, halo, padded, u, vol, index_offset, lattice_vector,
                 cbeta, inv_len, bond_len, sites, d_of):
    """Turn the bonds marked 2 in the listed (row, offset) pairs into 0 and list them.

    Returns the energy they held when they broke, c0 beta s^2 |xi| V_i V_j / 2 each [J].
    """
    n_sites = state.shape[0] // index_offset.shape[0]
    px, py = padded[0], padded[1]
    n = 0
    released = 0.0
    for q in range(rows.shape[0]):
        r, d = rows[q], dirs[q]
        i0 = halo[0] + px * ((r % ny + halo[1]) + py * (r // ny + halo[2]))
        for x in range(nx):
            f = d * n_sites + nx * r + x
            if state[f] == 2:
                state[f] = 0
                sites[n] = nx * r + x
                d_of[n] = d
                n += 1
                i = i0 + x
                j = i + index_offset[d]
                y2 = 0.0
                for c in range(3):
                    y2 += (lattice_vector[d, c] + (u[c, j] - u[c, i])) ** 2
                st = np.sqrt(y2) * inv_len[d] - 1.0
                released += 0.5 * cbeta[d] * st * st * bond_len[d] * vol[i] * vol[j]
    return released


@nb.njit(cache=True)
def _partner_sites(sites, offsets, shape, periodic):
    """Box index of site + offset (with the periodic image), per break."""
    out = np.empty(sites.shape[0], dtype=np.int64)
    for q in range(sites.shape[0]):
        out[q] = offset_site(sites[q], offsets[q], 1, shape, periodic)  # a bond's: inside
    return out


@nb.njit(cache=True)
def offset_site(s, offset, sign, shape, periodic):
    """Box index of site s plus sign x offset (the periodic image across a periodic face), -1
    past a face that is not periodic."""
    nx, ny = shape[0], shape[1]
    x = s % nx + sign * offset[0]
    y = (s // nx) % ny + sign * offset[1]
    z = s // (nx * ny) + sign * offset[2]
    c = (x, y, z)
    out = 0
    stride = 1
    for a in range(3):
        v = c[a]
        if v < 0 or v >= shape[a]:
            if not periodic[a]:
                return -1
            v %= shape[a]
        out += stride * v
        stride *= shape[a]
    return out


@nb.njit(cache=True)
def _intact_volume(particles, site, state, offsets, beta, shape, periodic, particle_at, volume,
                   padded_site, out):
    n_sites = shape[0] * shape[1] * shape[2]
    for q in range(particles.shape[0]):
        p = particles[q]
        s = site[p]
        acc = 0.0
        for sign in (1, -1):
            for d in range(offsets.shape[0]):
                other = offset_site(s, offsets[d], sign, shape, periodic)
                if other < 0:
                    continue
                from_site = s if sign == 1 else other
                if state[d * n_sites + from_site] == 1:
                    acc += beta[d] * volume[padded_site[particle_at[other]]]
        out[p] = acc
