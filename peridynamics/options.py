"""A solid's options: the choices each takes, and the check that refuses what cannot run
(:class:`~peridynamics.solid.Solid` calls it first)."""

from __future__ import annotations

import math

from .body import Body
from .integrators import INTEGRATORS
from .material import PMBMaterial

__all__ = ["BOND_KERNELS", "DAMPING_SCHEMES", "DYNAMICS", "check_options"]

#: the bond passes a solid can run (``Solid(bond_kernel=...)``)
BOND_KERNELS = ("stencil", "csr")
#: how the damping is integrated (``Solid(damping_scheme=...)``)
DAMPING_SCHEMES = ("explicit", "split")
#: how the solid moves (``Solid(dynamics=...)``): in time, or from equilibrium to equilibrium
DYNAMICS = ("inertial", "quasi-static")


def check_options(body: Body, material: PMBMaterial, integrator: str, damping: float,
                  background_damping: float, safety_factor: float, bond_kernel: str,
                  damping_scheme: str, dynamics: str, check_interval: int) -> None:
    """Refuse a solid's options that cannot run, naming the option and what it takes."""
    if not math.isclose(body.spacing, material.spacing, rel_tol=1e-12):
        raise ValueError(
            f"material.spacing = {material.spacing} differs from body.spacing = {body.spacing}"
        )
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator = {integrator!r}: expected one of {tuple(INTEGRATORS)}")
    for name, value in (("damping", damping), ("background_damping", background_damping)):
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"{name} = {value!r}: expected >= 0 in kg/(m^3 s)")
    if not 0.0 < safety_factor <= 1.0:
        raise ValueError(f"safety_factor = {safety_factor!r}: expected 0 < value <= 1")
    if bond_kernel not in BOND_KERNELS:
        raise ValueError(f"bond_kernel = {bond_kernel!r}: expected one of {BOND_KERNELS}")
    if damping_scheme not in DAMPING_SCHEMES:
        raise ValueError(f"damping_scheme = {damping_scheme!r}: expected one of "
                         f"{DAMPING_SCHEMES}")
    if dynamics not in DYNAMICS:
        raise ValueError(f"dynamics = {dynamics!r}: expected one of {DYNAMICS}")
    if int(check_interval) < 1:
        raise ValueError(f"check_interval = {check_interval!r}: expected >= 1")
