"""PMB (prototype microelastic brittle) material: micromodulus and critical stretch.

Equations 3.7-3.13 of the thesis give the micromodulus ``c0`` and the critical stretch ``s0``
from Young's modulus E, the fracture energy G0 and the horizon delta = m dx, by matching the
continuum integrals of the bond energy to the bulk strain energy 9 k s^2/2 and to G0.

On a discrete lattice with the partial-volume weights beta (4.2), the lattice sums differ from
those integrals (by about 13 % at m = 2), so two calibrations are offered:

``continuum``
    the thesis's formulas 3.12-3.13 as printed;
``lattice``
    c0 and s0 rescaled so that the discrete lattice, with its beta weights, reproduces the bulk
    strain energy density and the fracture energy G0 exactly.

Bond-based PMB fixes Poisson's ratio: 1/4 in 3D and plane strain, 1/3 in plane stress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "CALIBRATIONS",
    "DIMENSIONS",
    "PMBMaterial",
    "lattice_energy_ratios",
    "lattice_offsets",
    "partial_volume_factor",
]

DIMENSIONS = ("3d", "plane_stress", "plane_strain")
CALIBRATIONS = ("continuum", "lattice")


def partial_volume_factor(bond_length: np.ndarray | float, horizon: float, spacing: float):
    """Partial-volume correction beta of equation 4.2.

    Parameters
    ----------
    bond_length : array_like
        Reference bond length |xi| [m].
    horizon : float
        Horizon delta [m].
    spacing : float
        Lattice spacing dx [m].

    Returns
    -------
    ndarray
        beta in [0, 1]: 1 inside delta - dx/2, linear to 0 at delta + dx/2.
    """
    r = np.asarray(bond_length, dtype=np.float64)
    beta = (horizon + 0.5 * spacing - r) / spacing
    return np.clip(beta, 0.0, 1.0)


def lattice_offsets(horizon_ratio: float, dimension: str) -> np.ndarray:
    """Integer lattice offsets n (xi = n dx) of a full family, beta > 0, the origin excluded.

    A bond belongs to the family when |n| < m + 1/2 (beta of 4.2 is zero beyond).
    In 2D the offsets lie in the x-y plane.
    """
    r = horizon_ratio + 0.5
    k = math.floor(r)
    rng = np.arange(-k, k + 1)
    if dimension == "3d":
        g = np.stack(np.meshgrid(rng, rng, rng, indexing="ij"), axis=-1).reshape(-1, 3)
    else:
        g2 = np.stack(np.meshgrid(rng, rng, indexing="ij"), axis=-1).reshape(-1, 2)
        g = np.concatenate([g2, np.zeros((len(g2), 1), dtype=g2.dtype)], axis=1)
    n2 = (g * g).sum(axis=1)
    keep = (n2 > 0) & (n2 < r * r)
    return g[keep].astype(np.int64)


def lattice_energy_ratios(horizon_ratio: float, dimension: str = "3d") -> tuple[float, float]:
    """Lattice-sum over continuum-integral ratios for the bulk and the fracture energy.

    With the continuum micromodulus and critical stretch, a regular lattice with the beta
    weights of 4.2 stores ``bulk`` times the continuum strain energy density under isotropic
    stretch, and needs ``fracture`` times G0 to separate two halves across a lattice plane.

    Parameters
    ----------
    horizon_ratio : float
        m = delta / dx.
    dimension : str
        '3d', 'plane_stress' or 'plane_strain' (the ratios of the two 2D cases are equal).

    Returns
    -------
    (float, float)
        (bulk ratio, fracture ratio).
    """
    m = float(horizon_ratio)
    n = lattice_offsets(m, dimension).astype(np.float64)
    r = np.sqrt((n * n).sum(axis=1))  # |xi| / dx
    beta = partial_volume_factor(r, m, 1.0)
    if dimension == "3d":
        # W_lat / W_cont = (1/4) c0 dx^4 sum(beta r) / (pi c0 delta^4 / 4)        (3.7)
        bulk = (beta * r).sum() / (math.pi * m**4)
        # G_lat / G_cont = (1/2) c0 s0^2 dx^5 sum_{n_z>0} n_z r beta / (pi c0 s0^2 delta^5 / 10)  (3.9)
        up = n[:, 2] > 0
        fracture = 0.5 * (n[up, 2] * r[up] * beta[up]).sum() / (math.pi * m**5 / 10.0)
    else:
        # 2D: W_cont = pi c0 h s^2 delta^3 / 6, G_cont = h c0 s0^2 delta^4 / 4 (per unit area)
        bulk = 0.25 * (beta * r).sum() / (math.pi * m**3 / 6.0)
        up = n[:, 1] > 0
        fracture = 0.5 * (n[up, 1] * r[up] * beta[up]).sum() / (m**4 / 4.0)
    return float(bulk), float(fracture)


def _positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r}: expected a positive number") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} = {value!r}: expected a positive finite number (SI units)")
    return v


@dataclass(frozen=True)
class PMBMaterial:
    """A PMB material on a regular lattice of spacing ``spacing``.

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    density : float
        rho_s [kg/m^3].
    fracture_energy : float
        G0 [J/m^2].
    spacing : float
        Lattice spacing dx [m].
    horizon_ratio : float
        m = delta / dx (the thesis uses 2).
    dimension : str
        '3d' (default), 'plane_stress' or 'plane_strain'.
    thickness : float or None
        Out-of-plane thickness h [m] for the 2D cases (ignored in 3D; default dx in 2D).
    calibration : str
        'continuum' (thesis 3.12-3.13) or 'lattice' (discrete sums match 9 k s^2/2 and G0).
    """

    youngs_modulus: float
    density: float
    fracture_energy: float
    spacing: float
    horizon_ratio: float = 2.0
    dimension: str = "3d"
    thickness: float | None = None
    calibration: str = "lattice"
    _ratios: tuple[float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("youngs_modulus", "density", "fracture_energy", "spacing", "horizon_ratio"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        if self.dimension not in DIMENSIONS:
            raise ValueError(f"dimension = {self.dimension!r}: expected one of {DIMENSIONS}")
        if self.calibration not in CALIBRATIONS:
            raise ValueError(f"calibration = {self.calibration!r}: expected one of {CALIBRATIONS}")
        if self.horizon_ratio < 1.0 or self.horizon_ratio > 10.0:
            raise ValueError(
                f"horizon_ratio = {self.horizon_ratio}: expected 1 <= m <= 10 (the thesis uses 2)"
            )
        if self.dimension == "3d":
            object.__setattr__(self, "thickness", None)
        elif self.thickness is None:
            object.__setattr__(self, "thickness", self.spacing)
        else:
            object.__setattr__(self, "thickness", _positive("thickness", self.thickness))
        object.__setattr__(
            self, "_ratios", lattice_energy_ratios(self.horizon_ratio, self.dimension)
        )

    # -- elastic constants fixed by the bond-based model ------------------------------------
    @property
    def poisson_ratio(self) -> float:
        """nu: 1/4 in 3D and plane strain, 1/3 in plane stress (Cauchy relations)."""
        return 1.0 / 3.0 if self.dimension == "plane_stress" else 0.25

    @property
    def bulk_modulus(self) -> float:
        """k = E / (3 (1 - 2 nu)) [Pa] (3D bulk modulus, nu = 1/4 gives 2E/3)."""
        return self.youngs_modulus / (3.0 * (1.0 - 2.0 * 0.25))

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def horizon(self) -> float:
        """delta = m dx [m]."""
        return self.horizon_ratio * self.spacing

    @property
    def particle_volume(self) -> float:
        """Volume of one lattice particle: dx^3 in 3D, dx^2 h in 2D [m^3]."""
        if self.dimension == "3d":
            return self.spacing**3
        return self.spacing**2 * self.thickness

    @property
    def wave_speed(self) -> float:
        """c = sqrt(E / rho_s) [m/s], the thesis's maximum sound speed (4.4)."""
        return math.sqrt(self.youngs_modulus / self.density)

    @property
    def lattice_ratios(self) -> tuple[float, float]:
        """(bulk, fracture) lattice-sum / continuum ratios for this m and dimension."""
        return self._ratios

    # -- continuum calibration (3.12, 3.13) ---------------------------------------------------
    @property
    def continuum_micromodulus(self) -> float:
        """c0 of equation 3.12 [N/m^6]."""
        E, d = self.youngs_modulus, self.horizon
        if self.dimension == "3d":
            return 12.0 * E / (math.pi * d**4)
        if self.dimension == "plane_stress":
            return 9.0 * E / (math.pi * self.thickness * d**3)
        return 48.0 * E / (5.0 * math.pi * self.thickness * d**3)

    @property
    def continuum_critical_stretch(self) -> float:
        """s0 of equation 3.13 [-]."""
        E, G0, d = self.youngs_modulus, self.fracture_energy, self.horizon
        if self.dimension == "3d":
            return math.sqrt(5.0 * G0 / (9.0 * self.bulk_modulus * d))
        if self.dimension == "plane_stress":
            return math.sqrt(4.0 * math.pi * G0 / (9.0 * E * d))
        return math.sqrt(5.0 * math.pi * G0 / (12.0 * E * d))

    # -- the values the solver uses -----------------------------------------------------------
    @property
    def micromodulus(self) -> float:
        """c0 used by the solver [N/m^6] (continuum, or divided by the bulk lattice ratio)."""
        if self.calibration == "continuum":
            return self.continuum_micromodulus
        return self.continuum_micromodulus / self._ratios[0]

    @property
    def critical_stretch(self) -> float:
        """s0 used by the solver [-] (continuum, or rescaled so the lattice dissipates G0)."""
        if self.calibration == "continuum":
            return self.continuum_critical_stretch
        bulk, fracture = self._ratios
        return self.continuum_critical_stretch * math.sqrt(bulk / fracture)

    def thesis_time_step(self) -> float:
        """The thesis's explicit step bound dt_max = |xi|_min / sqrt(E/rho_s) (4.3, 4.4) [s]."""
        return self.spacing / self.wave_speed

    def to_dict(self) -> dict:
        """Plain dictionary of the constructor arguments (for HDF5 attributes and scenes)."""
        return {
            "youngs_modulus": self.youngs_modulus,
            "density": self.density,
            "fracture_energy": self.fracture_energy,
            "spacing": self.spacing,
            "horizon_ratio": self.horizon_ratio,
            "dimension": self.dimension,
            "thickness": self.thickness,
            "calibration": self.calibration,
        }
