"""The elastic constants a PMB lattice carries, measured and summed: the strain energy density
of a homogeneous strain at a particle with a full family, its lattice sum (3.7 summed over
the family), the continuum value the calibration aims at, and the cubic lattice's own Poisson
ratio and shear modulus (C12 / (C11 + C12) and C44 = C12, the Cauchy relation of a pair
potential). The tests (tests/peridynamics/test_peridynamics_elasticity.py) assert on them and
benchmarks/solid_checks.py records them."""

from __future__ import annotations

import math

import numpy as np

from peridynamics.body import Body
from peridynamics.material import PMBMaterial, lattice_offsets, partial_volume_factor
from peridynamics.solid import Solid

__all__ = ["continuum_energy", "energy_density_of_strain", "isotropic_stretch_energy",
           "lattice_poisson_ratio", "lattice_shear_modulus", "lattice_sum_energy"]


def _centre_block(mat: PMBMaterial) -> tuple[Solid, int]:
    """An anchored block (a prescribed field, no dynamics) whose centre particle has a full
    family, and that particle's index."""
    n = 2 * math.floor(mat.horizon_ratio + 0.5) + 1 + 2
    shape = (n, n, n) if mat.dimension == "3d" else (n, n)
    body = Body.box(shape, mat.spacing)
    body.anchored[:] = True
    solid = Solid(body, mat)
    centre = np.flatnonzero((body.lattice_index[:, :2] == n // 2).all(axis=1)
                            & (body.lattice_index[:, 2] == (n // 2 if mat.dimension == "3d"
                                                            else 0)))
    return solid, int(centre[0])


def isotropic_stretch_energy(mat: PMBMaterial, stretch: float) -> float:
    """W at a particle with a full family under an isotropic ``stretch`` (in the plane in
    2D): :func:`energy_density_of_strain` of ``stretch`` times the identity."""
    strain = np.eye(3) * stretch
    if mat.dimension != "3d":
        strain[2, 2] = 0.0
    return energy_density_of_strain(mat, strain)


def energy_density_of_strain(mat: PMBMaterial, strain: np.ndarray) -> float:
    """W [J/m^3] at a particle with a full family under the homogeneous ``strain`` (3 x 3)."""
    solid, centre = _centre_block(mat)
    solid.set_state(displacement=solid.reference_positions @ np.asarray(strain).T)
    return float(solid.strain_energy_density()[centre])


def lattice_sum_energy(mat: PMBMaterial, stretch: float) -> float:
    """W of an isotropic ``stretch`` summed on the lattice: (1/2) sum_j (c0 s^2 |xi| / 2)
    beta V over the full family (3.7)."""
    n = lattice_offsets(mat.horizon_ratio, mat.dimension).astype(float)
    r = np.sqrt((n * n).sum(axis=1)) * mat.spacing
    beta = partial_volume_factor(r, mat.horizon, mat.spacing)
    return float(0.25 * mat.micromodulus * stretch**2 * (r * beta).sum() * mat.particle_volume)


def continuum_energy(mat: PMBMaterial, stretch: float) -> float:
    """W of an isotropic ``stretch`` in the continuum: 9 k s^2 / 2 in 3D; equibiaxial in 2D,
    E / (1 - nu) s^2 (plane stress) and 2 (lambda + mu) s^2 (plane strain) at nu = 1/3, 1/4."""
    E = mat.youngs_modulus
    return {"3d": 4.5 * mat.bulk_modulus, "plane_stress": 1.5 * E,
            "plane_strain": 1.6 * E}[mat.dimension] * stretch**2


def lattice_poisson_ratio(mat: PMBMaterial) -> float:
    """nu of uniaxial stress along a lattice axis from the lattice's cubic C11 and C12."""
    n = lattice_offsets(mat.horizon_ratio, mat.dimension).astype(float)
    r = np.sqrt((n * n).sum(axis=1))
    w = partial_volume_factor(r, mat.horizon_ratio, 1.0) / r**3
    c11, c12 = (w * n[:, 0] ** 4).sum(), (w * n[:, 0] ** 2 * n[:, 1] ** 2).sum()
    return float(c12 / (c11 + c12) if mat.dimension == "3d" else c12 / c11)


def lattice_shear_modulus(mat: PMBMaterial) -> float:
    """C44 = C12 of the lattice (the Cauchy relation), from the lattice sum [Pa]."""
    n = lattice_offsets(mat.horizon_ratio, mat.dimension).astype(float) * mat.spacing
    r = np.sqrt((n * n).sum(axis=1))
    beta = partial_volume_factor(r, mat.horizon, mat.spacing)
    e = n / r[:, None]
    return float(0.5 * mat.micromodulus * mat.particle_volume
                 * (beta * r * e[:, 0] ** 2 * e[:, 1] ** 2).sum())
