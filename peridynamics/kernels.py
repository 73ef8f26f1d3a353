"""numba kernels of the solid step. Arrays and scalars in, outputs written in place.

Every bond loop visits each bond once (the owner i holds it) and writes to both ends; it runs
over the even particle chunks and then the odd ones (see ``neighbours``), so there is no write
conflict and the sums do not depend on the thread count.

Symbols: u displacement, v velocity, xi = dx n reference bond, eta = u_j - u_i, y = xi + eta,
s stretch, V particle volume, cb = c0 beta (tabulated by |n|^2).
"""

from __future__ import annotations

import numba as nb
import numpy as np

# FMA contraction only: no reassociation (sums stay in a fixed order) and NaN/inf keep their
# IEEE meaning (the instability check relies on them).
_FASTMATH = {"contract"}

__all__ = [
    "acceleration",
    "bond_forces",
    "drift",
    "intact_family_volume",
    "kick",
    "kinetic_energy",
    "replace_loads",
    "rk_stage",
    "tangent_stiffness_product",
    "unanchored",
]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def bond_forces(
    u,
    vol,
    indptr,
    partner,
    bond,
    chunk_start,
    bond_len,
    inv_len,
    cb,
    dx,
    s0,
    force,
    energy,
    nbroken,
    released,
    v,
    beta,
    vsum,
    with_velocity_sum,
):
    """Bond force density sum_j f beta V_j (3.4-3.6) with breaking in tension, never healing.

    Writes ``force`` (N, 3) [N/m^3]; ``energy[c]`` the strain energy of the bonds of chunk c
    [J] (w = c0 s^2 |xi| / 2 per bond, times beta V_i V_j); ``nbroken[c]`` the bonds that broke
    and ``released[c]`` their energy at the moment they broke [J]. With
    ``with_velocity_sum``, also ``vsum`` = sum_j beta V_j v_j over the intact bonds (for v_avg
    of 4.7), in the same pass.
    """
    n = u.shape[0]
    for i in nb.prange(n):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
        if with_velocity_sum:
            vsum[i, 0] = 0.0
            vsum[i, 1] = 0.0
            vsum[i, 2] = 0.0
    nchunk = chunk_start.shape[0] - 1
    for phase in range(2):
        for h in nb.prange((nchunk - phase + 1) // 2):
            c = phase + 2 * h
            e = 0.0
            e_chunk = 0.0
            er = 0.0
            nb_ = 0
            for i in range(chunk_start[c], chunk_start[c + 1]):
                uix, uiy, uiz = u[i, 0], u[i, 1], u[i, 2]
                vi = vol[i]
                fx = 0.0
                fy = 0.0
                fz = 0.0
                ax = 0.0
                ay = 0.0
                az = 0.0
                for k in range(indptr[i], indptr[i + 1]):
                    if bond[k, 3] == 0:
                        continue
                    j = partner[k]
                    bx = np.int32(bond[k, 0])
                    by = np.int32(bond[k, 1])
                    bz = np.int32(bond[k, 2])
                    n2 = bx * bx + by * by + bz * bz
                    # y = xi + eta, xi = dx n (3.2), eta = u_j - u_i (3.3)
                    yx = dx * bx + (u[j, 0] - uix)
                    yy = dx * by + (u[j, 1] - uiy)
                    yz = dx * bz + (u[j, 2] - uiz)
                    ly = np.sqrt(yx * yx + yy * yy + yz * yz)
                    il = inv_len[n2]
                    s = ly * il - 1.0  # stretch (3.5) with the deformed bond xi + eta
                    if s > s0:  # mu(s) = 0 for good (3.6): tension only, since s0 > 0
                        bond[k, 3] = 0
                        nb_ += 1
                        er += 0.5 * cb[n2] * s * s * bond_len[n2] * vi * vol[j]
                        continue
                    g = cb[n2] * s / ly  # c0 beta s / |y|: f beta = g y (3.4)
                    vj = vol[j]
                    e += (
                        g * s * ly * vj * bond_len[n2]
                    )  # c0 beta s^2 |xi| V_j (times V_i / 2 below)
                    gi = g * vj
                    gj = g * vi
                    fx += gi * yx
                    fy += gi * yy
                    fz += gi * yz
                    force[j, 0] -= gj * yx
                    force[j, 1] -= gj * yy
                    force[j, 2] -= gj * yz
                    if with_velocity_sum:
                        wj = beta[n2] * vj
                        wi = beta[n2] * vi
                        ax += wj * v[j, 0]
                        ay += wj * v[j, 1]
                        az += wj * v[j, 2]
                        vsum[j, 0] += wi * v[i, 0]
                        vsum[j, 1] += wi * v[i, 1]
                        vsum[j, 2] += wi * v[i, 2]
                force[i, 0] += fx
                force[i, 1] += fy
                force[i, 2] += fz
                if with_velocity_sum:
                    vsum[i, 0] += ax
                    vsum[i, 1] += ay
                    vsum[i, 2] += az
                e_chunk += 0.5 * vi * e
                e = 0.0
            energy[c] = e_chunk
            nbroken[c] = nb_
            released[c] = er


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def intact_family_volume(vol, indptr, partner, bond, chunk_start, beta, out):
    """Sum of intact bond volumes beta V_j of each particle (numerator of 3.14) [m^3]."""
    n = vol.shape[0]
    for i in nb.prange(n):
        out[i] = 0.0
    nchunk = chunk_start.shape[0] - 1
    for phase in range(2):
        for h in nb.prange((nchunk - phase + 1) // 2):
            c = phase + 2 * h
            for i in range(chunk_start[c], chunk_start[c + 1]):
                acc = 0.0
                for k in range(indptr[i], indptr[i + 1]):
                    if bond[k, 3] == 0:
                        continue
                    j = partner[k]
                    n2 = bond[k, 0] * bond[k, 0] + bond[k, 1] * bond[k, 1] + bond[k, 2] * bond[k, 2]
                    acc += beta[n2] * vol[j]
                    out[j] += beta[n2] * vol[i]
                out[i] += acc


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def family_velocity_sum(v, vol, indptr, partner, bond, chunk_start, beta, vsum):
    """vsum_i = sum_j beta V_j v_j over the intact bonds: with the intact family volume, the
    family's mean velocity v_avg,i of (4.7), the same sum the bond pass gives."""
    n = v.shape[0]
    for i in nb.prange(n):
        for d in range(3):
            vsum[i, d] = 0.0
    nchunk = chunk_start.shape[0] - 1
    for phase in range(2):
        for h in nb.prange((nchunk - phase + 1) // 2):
            c = phase + 2 * h
            for i in range(chunk_start[c], chunk_start[c + 1]):
                for k in range(indptr[i], indptr[i + 1]):
                    if bond[k, 3] == 0:
                        continue
                    j = partner[k]
                    n2 = bond[k, 0] * bond[k, 0] + bond[k, 1] * bond[k, 1] + bond[k, 2] * bond[k, 2]
                    wj = beta[n2] * vol[j]
                    wi = beta[n2] * vol[i]
                    for d in range(3):
                        vsum[i, d] += wj * v[j, d]
                        vsum[j, d] += wi * v[i, d]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def tangent_stiffness_product(u, w, vol, indptr, partner, bond, chunk_start, inv_len, cb, dx,
                              out):
    """out = -K_t(u) w: the change of the bond force density (3.4-3.6) along w at u.

    Per intact bond, y = xi + u_j - u_i, l = |y|, s = l / |xi| - 1: d(c0 beta s y / l) =
    (c0 beta / l) (s dy + y (y . dy) / l^2), dy = w_j - w_i (the tension's own transverse
    stiffness s / l holds a particle its last bonds hold in a line). At u = 0 it is the
    lattice linearised about the reference, -c0 beta V_j e e^T / |xi| a bond (e = xi / |xi|).
    """
    n = w.shape[0]
    for i in nb.prange(n):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
        out[i, 2] = 0.0
    nchunk = chunk_start.shape[0] - 1
    for phase in range(2):
        for h in nb.prange((nchunk - phase + 1) // 2):
            c = phase + 2 * h
            for i in range(chunk_start[c], chunk_start[c + 1]):
                for k in range(indptr[i], indptr[i + 1]):
                    if bond[k, 3] == 0:
                        continue
                    j = partner[k]
                    n2 = bond[k, 0] * bond[k, 0] + bond[k, 1] * bond[k, 1] + bond[k, 2] * bond[k, 2]
                    yx = dx * bond[k, 0] + u[j, 0] - u[i, 0]
                    yy = dx * bond[k, 1] + u[j, 1] - u[i, 1]
                    yz = dx * bond[k, 2] + u[j, 2] - u[i, 2]
                    l2 = yx * yx + yy * yy + yz * yz
                    ly = np.sqrt(l2)
                    st = ly * inv_len[n2] - 1.0
                    dyx, dyy, dyz = w[j, 0] - w[i, 0], w[j, 1] - w[i, 1], w[j, 2] - w[i, 2]
                    p = (yx * dyx + yy * dyy + yz * dyz) / l2
                    t = cb[n2] / ly
                    fx = t * (st * dyx + p * yx)
                    fy = t * (st * dyy + p * yy)
                    fz = t * (st * dyz + p * yz)
                    out[i, 0] += vol[j] * fx
                    out[i, 1] += vol[j] * fy
                    out[i, 2] += vol[j] * fz
                    out[j, 0] -= vol[i] * fx
                    out[j, 1] -= vol[i] * fy
                    out[j, 2] -= vol[i] * fz


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def acceleration(force, v, vsum, wsum, load, free, inertia, c, cb, a, damping_force):
    """a = (sum f beta V - c (v - v_avg) - c_b v + b) / rho_i (4.7) for free particles.

    ``inertia`` is rho_i per particle [kg/m^3]: rho_s, plus any added mass density the coupler
    gives the particles the fluid loads (``Solid.set_added_density``).

    ``vsum``/``wsum`` give v_avg = vsum / wsum (intact neighbourhood; v itself if empty).
    ``damping_force`` receives -c (v - v_avg) - c_b v [N/m^3]. Non-free particles get a = 0.
    """
    n = v.shape[0]
    for i in nb.prange(n):
        if not free[i]:
            for d in range(3):
                a[i, d] = 0.0
                damping_force[i, d] = 0.0
            continue
        for d in range(3):
            fd = -cb * v[i, d]
            if c != 0.0 and wsum[i] > 0.0:
                fd -= c * (v[i, d] - vsum[i, d] / wsum[i])
            damping_force[i, d] = fd
            a[i, d] = (force[i, d] + fd + load[i, d]) / inertia[i]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def replace_loads(load, new, free, inertia, a):
    """a += (new - load) / rho_i for the free particles, then load = new (every particle):
    a new load changes the acceleration by its difference only (forces, damping unchanged)."""
    for i in nb.prange(load.shape[0]):
        for d in range(3):
            if free[i]:
                a[i, d] += (new[i, d] - load[i, d]) / inertia[i]
            load[i, d] = new[i, d]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def kick(v, a, h, free):
    """v += h a for the free particles (half kick of velocity-Verlet)."""
    for i in nb.prange(v.shape[0]):
        if free[i]:
            v[i, 0] += h * a[i, 0]
            v[i, 1] += h * a[i, 1]
            v[i, 2] += h * a[i, 2]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def drift(u, v, h, free, anchored, v_prescribed, vol, load, damping_force, force, work):
    """u += h v (free) or h v_prescribed (anchored), with the work of this increment.

    work[i] for particle i: [0] loads b.du V, [1] damping forces fd.du V, [2] bond force on
    anchored particles f.du V (the anchors' work on the body is minus this) [J].
    """
    n = u.shape[0]
    for i in nb.prange(n):
        w0 = 0.0
        w1 = 0.0
        w2 = 0.0
        if free[i]:
            for d in range(3):
                du = h * v[i, d]
                u[i, d] += du
                w0 += load[i, d] * du
                w1 += damping_force[i, d] * du
        elif anchored[i]:
            for d in range(3):
                du = h * v_prescribed[i, d]
                u[i, d] += du
                v[i, d] = v_prescribed[i, d]
                w2 += force[i, d] * du
        work[i, 0] = w0 * vol[i]
        work[i, 1] = w1 * vol[i]
        work[i, 2] = w2 * vol[i]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def rk_stage(
    u,
    v,
    a,
    du_prev,
    dv_prev,
    dt,
    gamma,
    zeta,
    free,
    anchored,
    v_prescribed,
    vol,
    load,
    damping_force,
    force,
    work,
):
    """One stage of the low-storage RK3 (Wray; as in CaNS): q += dt (gamma F + zeta F_prev).

    F = (v, a); ``du_prev``/``dv_prev`` hold F of the previous stage and receive this one.
    ``work`` as in ``drift``.
    """
    n = u.shape[0]
    for i in nb.prange(n):
        w0 = 0.0
        w1 = 0.0
        w2 = 0.0
        if free[i]:
            for d in range(3):
                du = dt * (gamma * v[i, d] + zeta * du_prev[i, d])
                dv = dt * (gamma * a[i, d] + zeta * dv_prev[i, d])
                du_prev[i, d] = v[i, d]
                dv_prev[i, d] = a[i, d]
                u[i, d] += du
                v[i, d] += dv
                w0 += load[i, d] * du
                w1 += damping_force[i, d] * du
        elif anchored[i]:
            for d in range(3):
                du = dt * (gamma + zeta) * v_prescribed[i, d]
                u[i, d] += du
                v[i, d] = v_prescribed[i, d]
                w2 += force[i, d] * du
        work[i, 0] = w0 * vol[i]
        work[i, 1] = w1 * vol[i]
        work[i, 2] = w2 * vol[i]


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def kinetic_energy(v, vol, inertia, free, out):
    """out[i] = rho_i V |v|^2 / 2 for free particles [J] (rho_i per particle, see acceleration)."""
    for i in nb.prange(v.shape[0]):
        if free[i]:
            out[i] = 0.5 * inertia[i] * vol[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        else:
            out[i] = 0.0


@nb.njit(parallel=True, cache=True, error_model="numpy", fastmath=_FASTMATH)
def strain_energy_density(
    u, vol, indptr, partner, bond, chunk_start, bond_len, inv_len, cb, dx, out
):
    """Strain energy density W_i = (1/2) sum_j w beta V_j, w = c0 s^2 |xi| / 2 [J/m^3].

    Each intact bond's energy is split equally between its two particles (3.7 per particle).
    """
    n = u.shape[0]
    for i in nb.prange(n):
        out[i] = 0.0
    nchunk = chunk_start.shape[0] - 1
    for phase in range(2):
        for h in nb.prange((nchunk - phase + 1) // 2):
            c = phase + 2 * h
            for i in range(chunk_start[c], chunk_start[c + 1]):
                for k in range(indptr[i], indptr[i + 1]):
                    if bond[k, 3] == 0:
                        continue
                    j = partner[k]
                    bx = np.int32(bond[k, 0])
                    by = np.int32(bond[k, 1])
                    bz = np.int32(bond[k, 2])
                    n2 = bx * bx + by * by + bz * bz
                    yx = dx * bx + (u[j, 0] - u[i, 0])
                    yy = dx * by + (u[j, 1] - u[i, 1])
                    yz = dx * bz + (u[j, 2] - u[i, 2])
                    s = np.sqrt(yx * yx + yy * yy + yz * yz) * inv_len[n2] - 1.0
                    w = 0.25 * cb[n2] * s * s * bond_len[n2]  # half of w = c0 s^2 |xi| / 2
                    out[i] += w * vol[j]
                    out[j] += w * vol[i]


@nb.njit(cache=True, inline="always")
def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]  # path halving
        i = parent[i]
    return i


@nb.njit(cache=True)
def unanchored(indptr, partner, bond, anchored, eroded):
    """Particles (not eroded) that no path of intact bonds joins to an anchored particle: the
    fragments a crack has cut off. One union-find pass over the bonds (serial: the joins do
    not split into independent chunks)."""
    n = indptr.shape[0] - 1
    parent = np.arange(n)
    for i in range(n):
        if eroded[i]:
            continue
        for k in range(indptr[i], indptr[i + 1]):
            j = partner[k]
            if bond[k, 3] == 0 or eroded[j]:
                continue
            ri = _root(parent, i)
            rj = _root(parent, j)
            if ri < rj:
                parent[rj] = ri
            elif rj < ri:
                parent[ri] = rj
    held = np.zeros(n, np.bool_)
    for i in range(n):
        if anchored[i]:
            held[_root(parent, i)] = True
    out = np.zeros(n, np.bool_)
    for i in range(n):
        out[i] = not eroded[i] and not held[_root(parent, i)]
    return out
