"""Time integrators: velocity-Verlet (default) and the thesis's low-storage RK3.

Each integrator is a flat sequence of named calls on a ``Solid``; the arithmetic is in
``kernels``. The RK3 is the Wray scheme used by CaNS (the code the thesis builds on):

    q_k = q_{k-1} + dt (gamma_k F(q_{k-1}) + zeta_k F(q_{k-2})),
    gamma = (8/15, 5/12, 3/4),  zeta = (0, -17/60, -5/12),

with q = (u, v) and F = (v, a). It keeps two registers per unknown (low storage).

Either runs with the damping split off (``take_step``, ``damping_scheme = 'split'``): half a
step of the damping alone (``relax_damping``), the undamped step, half a step of the damping.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import kernels as K

if TYPE_CHECKING:  # pragma: no cover
    from .solid import Solid

__all__ = ["INTEGRATORS", "RK3_GAMMA", "RK3_ZETA", "relax_damping", "rk3_step", "rkl_stages",
           "take_step", "verlet_step"]

RK3_GAMMA = (8.0 / 15.0, 5.0 / 12.0, 3.0 / 4.0)
RK3_ZETA = (0.0, -17.0 / 60.0, -5.0 / 12.0)


def verlet_step(solid: Solid, dt: float) -> None:
    """Kick-drift-kick velocity-Verlet; damping uses the half-step velocity."""
    solid.kick(0.5 * dt)
    solid.drift(dt)
    solid.compute_bond_forces()
    solid.update_damage()
    solid.compute_acceleration()
    solid.kick(0.5 * dt)


def rk3_step(solid: Solid, dt: float) -> None:
    """Three low-storage RK3 stages, each from the forces at the stage's start."""
    for gamma, zeta in zip(RK3_GAMMA, RK3_ZETA, strict=True):
        solid.compute_bond_forces()
        solid.update_damage()
        solid.compute_acceleration()
        solid.rk_stage(dt, gamma, zeta)


INTEGRATORS = {"verlet": verlet_step, "rk3": rk3_step}


def rkl_stages(tau_rate: float) -> int:
    """Stages s of an RKL2 step whose stability, tau rho <= (s^2 + s - 2) / 2, covers the
    damping's spectral radius rho over tau (``tau_rate`` = tau rho) with a 20 % margin; 2 at
    least."""
    s = 2
    while (s * s + s - 2) / 2 < 1.2 * tau_rate:
        s += 1
    return s


def relax_damping(solid: Solid, h: float) -> None:
    """The damping alone over ``h`` (split damping): dv/dt = (-c (v - v_avg) - c_b v) / rho_i
    by one Runge-Kutta-Legendre step (RKL2; Meyer, Balsara and Aslam, J. Comput. Phys. 257,
    2014): second order, stable for any h with s ~ sqrt(h rho) stages, each one family sum.
    The family means move with the stages, so a long wave of relative motion decays at its own
    rate c lambda / rho (not capped as by holding the means). The kinetic energy it takes is
    the damping's work; the stored acceleration holds no damping."""
    b = solid.bonds
    v = solid.velocity
    # the damping's spectral radius: (2 c + c_b) / rho_i at most (Gershgorin)
    rate = (2.0 * solid.damping + solid.background_damping) / float(solid.inertia.min())
    if rate <= 0.0 or h <= 0.0:
        return
    s = rkl_stages(h * rate)
    before = solid.kinetic_energy()
    if getattr(solid, "_rkl", None) is None:  # five work arrays, made once
        solid._rkl = tuple(np.zeros_like(v) for _ in range(5))
    m0, m1, *spare = solid._rkl

    def m_of(y, out):
        K.family_velocity_sum(y, solid.volume, b.indptr, b.partner, b.bond, b.chunk_start,
                              b.beta, solid._vsum)
        K.damping_acceleration(y, solid._vsum, solid.intact_volume, solid.free, solid.inertia,
                               solid.damping, solid.background_damping, out)

    y0 = v  # Y_0 is read by every stage: the stages go to the spare arrays, Y_s back into v
    m_of(y0, m0)
    w1 = 4.0 / (s * s + s - 2)
    bj = [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0] + [(j * j + j - 2) / (2.0 * j * (j + 1))
                                              for j in range(3, s + 1)]
    y1, y2, free = spare[0], y0, spare[1:]
    K.rkl_stage(y1, y0, y0, y0, m0, m0, 1.0, 0.0, bj[1] * w1, 0.0, h, solid.free)  # Y_1
    for j in range(2, s + 1):
        mu = (2 * j - 1) / j * bj[j] / bj[j - 1]
        nu = -(j - 1) / j * bj[j] / bj[j - 2]
        m_of(y1, m1)
        out = free.pop()
        K.rkl_stage(out, y1, y2, y0, m1, m0, mu, nu, mu * w1, -(1.0 - bj[j - 1]) * mu * w1, h,
                    solid.free)
        if y2 is not y0:
            free.append(y2)  # the buffers rotate: no stage is copied
        y1, y2 = out, y1
    v[:] = y1
    solid.damping_work += solid.kinetic_energy() - before


def take_step(solid: Solid, dt: float) -> None:
    """One step of the solid's integrator; with ``damping_scheme = 'split'`` between two half
    steps of the damping alone (Strang splitting: the integrator then sees no damping)."""
    if solid.damping_scheme == "split":
        relax_damping(solid, 0.5 * dt)
        INTEGRATORS[solid.integrator](solid, dt)
        relax_damping(solid, 0.5 * dt)
    else:
        INTEGRATORS[solid.integrator](solid, dt)

