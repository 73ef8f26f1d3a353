"""Critical time step of the explicit schemes on the PMB lattice.

The linearised lattice is M u'' = -K u with a uniform mass rho_s per unit volume. For the
infinite lattice the acceleration of a plane wave exp(i k.x) is -D(k) u with the dynamical
matrix

    D(k) = (c0 / rho_s) sum_n beta_n V / |xi_n| e_n e_n^T (1 - cos(k . xi_n)),

and omega_max^2 = max_k lambda_max(D(k)). Removing bonds (free surfaces, damage) or particles
(anchors) only lowers the spectrum (the body's stiffness is below the principal submatrix of
the infinite lattice's in the Loewner order), so omega_max of the infinite lattice bounds every
body on the same lattice. The critical steps of the undamped test equation x'' = -omega^2 x are

    velocity-Verlet: dt_crit = 2 / omega_max,    RK3 (any 3-stage, 3rd order): sqrt(3)/omega_max,

the latter from |1 + z + z^2/2 + z^3/6| <= 1 on the imaginary axis. With damping the bound is
found numerically from the amplification matrix of x'' = -omega^2 x - gamma x'.

Two estimates are given for comparison: the thesis's dt_max = |xi|_min / sqrt(E/rho_s) (4.3,
4.4) and the Silling-Askari bound dt = sqrt(2 rho_s / sum_j c0 beta V_j / |xi_j|).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .material import PMBMaterial, lattice_offsets, partial_volume_factor

__all__ = [
    "SCHEMES",
    "amplification_radius",
    "critical_time_step",
    "instability_message",
    "lattice_max_frequency",
    "silling_askari_time_step",
    "stable_time_step",
]

SCHEMES = ("verlet", "rk3")


def _bond_stiffness(material: PMBMaterial):
    dim = material.dimension
    n = lattice_offsets(material.horizon_ratio, dim).astype(np.float64)
    r = np.sqrt((n * n).sum(axis=1))
    beta = partial_volume_factor(r, material.horizon_ratio, 1.0)
    xi = n * material.spacing
    length = r * material.spacing
    kb = material.micromodulus * beta * material.particle_volume / length / material.density
    e = xi / length[:, None]
    return xi, kb, e


def _dynamical_max(k: np.ndarray, xi, kb, e) -> np.ndarray:
    """lambda_max(D(k)) for wave vectors k (M, 3) [1/s^2]."""
    w = kb[None, :] * (1.0 - np.cos(k @ xi.T))  # (M, B)
    d = np.einsum("mb,bi,bj->mij", w, e, e)
    return np.linalg.eigvalsh(d)[:, -1]


def lattice_max_frequency(material: PMBMaterial, resolution: int = 25) -> float:
    """omega_max [rad/s] of the infinite lattice (cached per material; see ``_max_frequency``)."""
    return _max_frequency(material, resolution)


@functools.lru_cache(maxsize=64)
def _max_frequency(material: PMBMaterial, resolution: int) -> float:
    """omega_max [rad/s] of the infinite lattice: grid search of the Brillouin zone, refined.

    D(k) is even in k and has the cubic (square in 2D) symmetry of the lattice, so the grid
    covers 0 <= k_a <= pi/dx; the best grid point is refined by Nelder-Mead.
    """
    from scipy.optimize import minimize

    xi, kb, e = _bond_stiffness(material)
    dx = material.spacing
    t = np.linspace(0.0, math.pi / dx, resolution)
    if material.dimension == "3d":
        g = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1).reshape(-1, 3)
    else:
        g2 = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
        g = np.concatenate([g2, np.zeros((len(g2), 1))], axis=1)
    lam = np.concatenate(
        [_dynamical_max(g[s : s + 4096], xi, kb, e) for s in range(0, len(g), 4096)]
    )
    best = g[np.argmax(lam)]
    ndim = 3 if material.dimension == "3d" else 2

    def neg(q):
        k = np.zeros((1, 3))
        k[0, :ndim] = q * (math.pi / dx)
        return -_dynamical_max(k, xi, kb, e)[0]

    res = minimize(
        neg,
        best[:ndim] / (math.pi / dx),
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-14 * lam.max(), "maxiter": 4000},
    )
    return math.sqrt(max(-res.fun, lam.max()))


def silling_askari_time_step(material: PMBMaterial) -> float:
    """Silling-Askari bound sqrt(2 rho_s / sum_j c0 beta V_j / |xi_j|) [s] for a full family."""
    _, kb, _ = _bond_stiffness(material)
    return math.sqrt(2.0 / kb.sum())


def amplification_radius(scheme: str, omega_dt: float, gamma_dt: float = 0.0) -> float:
    """Spectral radius of one step of ``scheme`` on x'' = -omega^2 x - gamma x'.

    ``omega_dt`` = omega dt, ``gamma_dt`` = gamma dt. Verlet uses the damping force of the
    half-step velocity, as ``Solid`` does.
    """
    w2, g = omega_dt**2, gamma_dt
    if scheme == "verlet":
        # state (x, v, a); a_{n+1} = -w2 x_{n+1} - g v_{n+1/2} (dt = 1 units)
        def step(x, v, a):
            vh = v + 0.5 * a
            x1 = x + vh
            a1 = -w2 * x1 - g * vh
            return np.array([x1, vh + 0.5 * a1, a1])

        m = np.column_stack([step(*col) for col in np.eye(3)])
    elif scheme == "rk3":
        lam = np.array([[0.0, 1.0], [-w2, -g]])
        eye = np.eye(2)
        m = eye + lam + lam @ lam / 2.0 + lam @ lam @ lam / 6.0
    else:
        raise ValueError(f"scheme = {scheme!r}: expected one of {SCHEMES}")
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def critical_time_step(
    omega_max: float, scheme: str = "verlet", damping_rate: float = 0.0
) -> float:
    """Largest dt with every mode up to ``omega_max`` [rad/s] stable.

    ``damping_rate`` gamma [1/s] is the largest damping rate of a mode; 0 gives the closed
    forms 2/omega_max (Verlet) and sqrt(3)/omega_max (RK3).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"scheme = {scheme!r}: expected one of {SCHEMES}")
    base = (2.0 if scheme == "verlet" else math.sqrt(3.0)) / omega_max
    if damping_rate <= 0.0:
        return base

    def stable(dt: float) -> bool:
        # every mode up to omega_max, with the damping rate at its two extremes
        for w in np.linspace(0.0, omega_max, 65)[1:]:
            for g in (0.0, damping_rate):
                if amplification_radius(scheme, w * dt, g * dt) > 1.0 + 1e-12:
                    return False
        return True

    lo, hi = 0.0, 2.0 * base
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def stable_time_step(
    material: PMBMaterial,
    scheme: str = "verlet",
    damping: float = 0.0,
    background_damping: float = 0.0,
    safety_factor: float = 0.9,
) -> float:
    """Default step: ``safety_factor`` times the critical step of the lattice [s].

    ``damping`` is c of 4.7 and ``background_damping`` c_b of the absolute term c_b v
    [kg/(m^3 s)]; the largest modal damping rate is (2 c + c_b) / rho_s.
    """
    if not 0.0 < safety_factor <= 1.0:
        raise ValueError(f"safety_factor = {safety_factor}: expected 0 < value <= 1")
    omega = lattice_max_frequency(material)
    gamma = (2.0 * damping + background_damping) / material.density
    return safety_factor * critical_time_step(omega, scheme, gamma)


def instability_message(seen: str, time_step: float, critical: float, integrator: str,
                        omega_max: float, damping_rate: float) -> str:
    """The message of an unstable solid: what was ``seen``, the time step against the
    integrator's bound (undamped 2/omega_max for Verlet, sqrt(3)/omega_max for RK3, lowered by
    the damping rate (2 c + c_b) / rho_s [1/s]), and what to change."""
    undamped = (2.0 if integrator == "verlet" else math.sqrt(3.0)) / omega_max
    text = (
        f"{seen}. The time step {time_step:.6g} s is compared with the critical step "
        f"{critical:.6g} s of {integrator} "
        f"({'2' if integrator == 'verlet' else 'sqrt(3)'}/omega_max = {undamped:.6g} s, "
        f"omega_max = {omega_max:.6g} rad/s"
    )
    if damping_rate == 0.0:
        return text + "); reduce time_step (or safety_factor)"
    return text + (
        f" undamped; the damping rate (2 c + c_b) / rho_s = {damping_rate:.6g} 1/s lowers it, "
        f"and rate x dt = {damping_rate * time_step:.3g}, where the damping alone needs below "
        "2); reduce time_step (or safety_factor, which follows the damped bound when time_step "
        "is not set), or lower damping / background_damping"
    )
