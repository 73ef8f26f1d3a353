"""Time integrators: velocity-Verlet (default) and the thesis's low-storage RK3.

Each integrator is a flat sequence of named calls on a ``Solid``; the arithmetic is in
``kernels``. The RK3 is the Wray scheme used by CaNS (the code the thesis builds on):

    q_k = q_{k-1} + dt (gamma_k F(q_{k-1}) + zeta_k F(q_{k-2})),
    gamma = (8/15, 5/12, 3/4),  zeta = (0, -17/60, -5/12),

with q = (u, v) and F = (v, a). It keeps two registers per unknown (low storage).

Either runs with the damping split off (``take_step``, ``damping_scheme = 'split'``): half a
step of the damping alone (``damping_split``), the undamped step, half a step of the damping.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from .solid import Solid

__all__ = ["INTEGRATORS", "RK3_GAMMA", "RK3_ZETA", "rk3_step", "take_step", "verlet_step"]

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


def take_step(solid: Solid, dt: float) -> None:
    """One step of the solid's integrator; with ``damping_scheme = 'split'`` between two half
    steps of the damping alone (Strang splitting: the integrator then sees no damping)."""
    if solid.split_damping is not None:
        solid.split_damping.relax(0.5 * dt)
        INTEGRATORS[solid.integrator](solid, dt)
        solid.split_damping.relax(0.5 * dt)
    else:
        INTEGRATORS[solid.integrator](solid, dt)
