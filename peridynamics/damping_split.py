"""The damping alone, split from the step: one Runge-Kutta-Legendre step of (4.7)'s damping.

With ``damping_scheme = 'split'`` the integrators take the undamped step between two half steps
of

    dv_i/dt = (-c (v_i - v_avg,i) - c_b v_i) / rho_i,   v_avg,i = sum_j beta V_j v_j / W_i

(the intact family's mean velocity, W_i its volume). ``SplitDamping`` integrates it by one RKL2
step (Meyer, Balsara and Aslam, J. Comput. Phys. 257, 2014): second order, stable for any step
with s ~ sqrt(h rho) stages, rho the damping's spectral radius, each stage one family sum. The
family means move with the stages, so a long wave of relative motion decays at its own rate.

The family sum is the step's whole cost. On a lattice body (the stencil bond pass) it is taken
in dense stencil form (``DenseFamilySum``): every site's family is the same set of offsets, so
the sum is that over all offsets, one shifted multiply-add of the padded box per offset (no
index, no branch: vectorised), less the bonds that are not intact, a list rebuilt only when the
bond states changed (``StencilBonds.version``). Otherwise the CSR sum
(``kernels.family_velocity_sum``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from . import kernels as K
from .stencil import StencilBonds, _fill_halo, _from_padded, _to_padded, offset_site

if TYPE_CHECKING:  # pragma: no cover
    from .solid import Solid

__all__ = ["DenseFamilySum", "SplitDamping", "rkl_stages"]

# FMA contraction only, as in ``kernels``: sums in a fixed order whatever the thread count
_FASTMATH = {"contract"}
BLOCK = 2048
"""Padded sites per block of the dense sum (3 components x 2048 doubles stay in L1/L2)."""


def rkl_stages(tau_rate: float) -> int:
    """Stages s of an RKL2 step whose stability, tau rho <= (s^2 + s - 2) / 2, covers the
    damping's spectral radius rho over tau (``tau_rate`` = tau rho) with a 20 % margin; 2 at
    least."""
    s = 2
    while (s * s + s - 2) / 2 < 1.2 * tau_rate:
        s += 1
    return s


class DenseFamilySum:
    """vsum_i = sum_j beta V_j v_j over the intact bonds of a lattice body (see the module doc).

    The same sum as ``kernels.family_velocity_sum`` to round-off (another order of addition).
    """

    def __init__(self, stencil: StencilBonds) -> None:
        self.stencil = stencil
        half = stencil.index_offset
        pad = (-2 * len(half)) % 4  # the sum takes four offsets a sweep: zero-weight ones fill
        self.index_offset = np.concatenate([half, -half, np.zeros(pad, dtype=half.dtype)])
        self.beta = np.concatenate([stencil.beta, stencil.beta, np.zeros(pad)])
        size = int(np.prod(stencil.padded))
        self._vv, self._y, self._sum = (np.zeros((3, size)) for _ in range(3))
        self.lo = int(stencil.padded_site.min())
        self.hi = int(stencil.padded_site.max()) + 1
        self._missing_for = -1  # the version of the bond states the list below was made for
        self.missing_i = np.zeros(0, dtype=np.int64)
        self.missing_j = np.zeros(0, dtype=np.int64)
        self.missing_beta = np.zeros(0)

    def refresh(self) -> None:
        """Rebuild the list of bonds not intact (between two particles) if the states changed."""
        st = self.stencil
        if st.version == self._missing_for:
            return
        self.missing_i, self.missing_j, self.missing_beta = _missing_bonds(
            st.state, st.offsets, st.beta, st.shape, st.periodic, st.particle_at,
            st.padded_site)
        self._missing_for = st.version

    def padded(self, y: np.ndarray, out: np.ndarray) -> None:
        """out = the sum of the velocities ``y``, both (3, M) on the padded box's sites."""
        st = self.stencil
        self.refresh()
        _weigh(y, st.volume, self.lo, self.hi, self._vv)
        _fill_halo(self._vv, st.shape, st.halo, st.periodic)
        _dense_sum(self._vv, self.index_offset, self.beta, self.lo, self.hi, out)
        _subtract_missing(self._vv, self.missing_i, self.missing_j, self.missing_beta, out)

    def __call__(self, v: np.ndarray, out: np.ndarray) -> None:
        """out (N, 3) = the sum of the particles' velocities ``v`` (N, 3)."""
        site = self.stencil.padded_site
        _to_padded(v, site, self._y)
        self.padded(self._y, self._sum)
        _from_padded(self._sum, site, out)


class SplitDamping:
    """The damping alone over a time ``h`` on one ``Solid`` (its work arrays made once).

    The stages work on arrays (3, M) of a layout of their own: the padded box of the stencil
    pass (M its sites; the particles' velocities in once, out once a step), or the particles
    (M = N) with the CSR sum. Per site the stage needs only p = (c + c_b) / rho_i and
    q = c / (rho_i W_i), the damping's acceleration being -p y + q vsum (0 where the particle
    is not free, c left out where its family is empty), refreshed at each step (the added mass
    and the detachments change them).
    """

    def __init__(self, solid: Solid) -> None:
        self.solid = solid
        st = solid._stencil
        self.dense = None if st is None else DenseFamilySum(st)
        if st is None:
            size, self.site, self.lo, self.hi = solid.n_particles, np.arange(solid.n_particles), \
                0, solid.n_particles
        else:
            size, self.site = int(np.prod(st.padded)), st.padded_site
            self.lo, self.hi = self.dense.lo, self.dense.hi
        self._work = tuple(np.zeros((3, size)) for _ in range(5))  # Y0, M0, sum and 2 stages
        self._p, self._q = np.zeros(size), np.zeros(size)
        self._free = np.zeros(size, dtype=np.bool_)

    def _family_sum(self, y: np.ndarray, out: np.ndarray) -> None:
        s = self.solid
        if self.dense is not None:
            self.dense.padded(y, out)
            return
        b, yt, st = s.bonds, np.ascontiguousarray(y.T), np.empty((s.n_particles, 3))
        K.family_velocity_sum(yt, s.volume, b.indptr, b.partner, b.bond, b.chunk_start, b.beta,
                              st)
        out[:] = st.T

    def _coefficients(self) -> None:
        s = self.solid
        has_family = s.intact_volume > 0.0
        p = np.where(s.free, (s.background_damping + s.damping * has_family) / s.inertia, 0.0)
        q = np.where(s.free & has_family, s.damping / (s.inertia * np.where(has_family,
                                                                           s.intact_volume, 1.0)),
                     0.0)
        self._p[self.site], self._q[self.site], self._free[self.site] = p, q, s.free

    def relax(self, h: float) -> None:
        """One RKL2 step of the damping alone over ``h`` on the solid's velocity. The kinetic
        energy it takes is the damping's work; the stored acceleration holds no damping."""
        solid = self.solid
        # the damping's spectral radius: (2 c + c_b) / rho_i at most (Gershgorin)
        rate = (2.0 * solid.damping + solid.background_damping) / float(solid.inertia.min())
        if rate <= 0.0 or h <= 0.0:
            return
        s = rkl_stages(h * rate)
        before = solid.kinetic_energy()
        self._coefficients()
        y0, m0, vsum, *spare = self._work
        _to_padded(solid.velocity, self.site, y0)
        self._family_sum(y0, vsum)
        _rate(m0, y0, vsum, self._p, self._q, self._free, self.lo, self.hi)  # M(Y_0)
        w1 = 4.0 / (s * s + s - 2)
        bj = [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0] + [(j * j + j - 2) / (2.0 * j * (j + 1))
                                                  for j in range(3, s + 1)]
        y1, y2 = spare
        _stage(y1, y0, y0, y0, vsum, self._p, self._q, m0, 1.0, 0.0, 0.0, bj[1] * w1 * h,
               self._free, self.lo, self.hi)  # Y_1 = Y_0 + w1 b1 h M(Y_0)
        prev, last = y0, y1
        for j in range(2, s + 1):
            mu = (2 * j - 1) / j * bj[j] / bj[j - 1]
            nu = -(j - 1) / j * bj[j] / bj[j - 2]
            self._family_sum(last, vsum)
            out = y2 if prev is y0 else prev  # the buffers rotate: no stage is copied
            _stage(out, last, prev, y0, vsum, self._p, self._q, m0, mu, nu, mu * w1 * h,
                   -(1.0 - bj[j - 1]) * mu * w1 * h, self._free, self.lo, self.hi)
            prev, last = last, out
        _from_padded(last, self.site, solid.velocity)
        solid.damping_work += solid.kinetic_energy() - before


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def _rate(out, y, vsum, p, q, free, lo, hi):
    """out = M(y) = -p y + q vsum, the damping's acceleration (vsum that of y), on the free
    sites; 0 on the others."""
    for k in nb.prange(lo, hi):
        for c in range(3):
            out[c, k] = -p[k] * y[c, k] + q[k] * vsum[c, k] if free[k] else 0.0


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def _stage(out, y1, y2, y0, vsum, p, q, m0, mu, nu, a, g, free, lo, hi):
    """out = mu y1 + nu y2 + (1 - mu - nu) y0 + a M(y1) + g m0 on the free sites, y0 on the
    others; M(y1) = -p y1 + q vsum, vsum that of y1 (one RKL2 stage)."""
    for k in nb.prange(lo, hi):
        for c in range(3):
            if free[k]:
                m1 = -p[k] * y1[c, k] + q[k] * vsum[c, k]
                out[c, k] = (mu * y1[c, k] + nu * y2[c, k] + (1.0 - mu - nu) * y0[c, k]
                             + a * m1 + g * m0[c, k])
            else:
                out[c, k] = y0[c, k]


@nb.njit(parallel=True, cache=True)
def _weigh(y, vol, lo, hi, out):
    """out[:, k] = V_k y[:, k] on the sites [lo, hi) (the halos are filled after)."""
    for k in nb.prange(lo, hi):
        out[0, k] = vol[k] * y[0, k]
        out[1, k] = vol[k] * y[1, k]
        out[2, k] = vol[k] * y[2, k]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def _dense_sum(vv, index_offset, beta, lo, hi, out):
    """out[:, k] = sum_d beta_d vv[:, k + o_d] for k in [lo, hi), block by block."""
    nblock = (hi - lo + BLOCK - 1) // BLOCK
    ndir = index_offset.shape[0]
    for b in nb.prange(nblock):
        k0 = lo + b * BLOCK
        n = min(BLOCK, hi - k0)
        for c in range(3):
            oc = out[c, k0:k0 + n]
            for k in range(n):
                oc[np.uint64(k)] = 0.0
            for d in range(0, ndir, 4):  # four offsets a sweep: a quarter of the loads of oc
                o0, o1, o2, o3 = (k0 + index_offset[d], k0 + index_offset[d + 1],
                                  k0 + index_offset[d + 2], k0 + index_offset[d + 3])
                v0, v1, v2, v3 = vv[c, o0:o0 + n], vv[c, o1:o1 + n], vv[c, o2:o2 + n], \
                    vv[c, o3:o3 + n]
                w0, w1, w2, w3 = beta[d], beta[d + 1], beta[d + 2], beta[d + 3]
                for ks in range(n):  # unsigned indices: no wrap-around check, so it vectorises
                    k = np.uint64(ks)
                    oc[k] += w0 * v0[k] + w1 * v1[k] + w2 * v2[k] + w3 * v3[k]


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _subtract_missing(vv, mi, mj, mbeta, out):
    """Take the bonds that are not intact out of the dense sum (both ends)."""
    for q in range(mi.shape[0]):
        i, j, w = mi[q], mj[q], mbeta[q]
        for c in range(3):
            out[c, i] -= w * vv[c, j]
            out[c, j] -= w * vv[c, i]


@nb.njit(cache=True)
def _missing_bonds(state, offsets, beta, shape, periodic, particle_at, padded_site):
    """(padded i, padded j, beta) of every half-stencil pair of two particles whose bond is
    not intact (broken, or never made)."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    n_sites = nx * ny * nz
    ndir = offsets.shape[0]
    count = 0
    for f in range(state.shape[0]):
        if state[f] != 1:
            count += 1
    mi = np.empty(count, dtype=np.int64)
    mj = np.empty(count, dtype=np.int64)
    mb = np.empty(count)
    m = 0
    for d in range(ndir):
        for s in range(n_sites):
            if state[d * n_sites + s] == 1 or particle_at[s] < 0:
                continue
            partner = offset_site(s, offsets[d], 1, shape, periodic)
            if partner < 0 or particle_at[partner] < 0:
                continue
            t = particle_at[partner]
            mi[m] = padded_site[particle_at[s]]
            mj[m] = padded_site[t]
            mb[m] = beta[d]
            m += 1
    return mi[:m], mj[:m], mb[:m]
