"""Every unit conversion between the non-dimensional fluid and the dimensional solid.

The fluid runs in units of L0 (length), U0 (velocity), T0 = L0/U0 (time) and rho_f (density);
the solid in SI. Thesis section 4.1.3-4.2:

- lengths x = X / L0 (4.13), velocities u = V / U0, times t = T / T0;
- the force density scale f* = rho_f U0^2 / L0 (4.11-4.12): a non-dimensional force per unit
  volume f becomes b = f* f [N/m^3];
- the interface stress of a surface marker (5.7): tau = F rho_f U0^2 dx^3 / dx^2 [Pa], with F the
  marker's non-dimensional force per unit volume and dx the non-dimensional spacing;
- the similarity groups (4.16): Re = rho_f U0 L0 / mu, Phi2 = E / (rho_s U0^2),
  Phi3 = rho_f / rho_s.

Nothing else in erosim converts units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Scaling", "similar_material", "similarity_groups"]


@dataclass(frozen=True)
class Scaling:
    """Reference scales of a coupled run.

    Parameters
    ----------
    length : float
        L0 [m] (the channel height scale; thesis 0.1).
    velocity : float
        U0 [m/s] (the bulk velocity; thesis 0.5).
    fluid_density : float
        rho_f [kg/m^3] (thesis 1000).
    """

    length: float
    velocity: float
    fluid_density: float

    def __post_init__(self) -> None:
        for name in ("length", "velocity", "fluid_density"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"Scaling.{name} = {value!r}: expected a positive number")

    # -- scales ---------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """T0 = L0 / U0 [s]."""
        return self.length / self.velocity

    @property
    def force_density(self) -> float:
        """f* = rho_f U0^2 / L0 [N/m^3] (4.11)."""
        return self.fluid_density * self.velocity**2 / self.length

    @property
    def stress(self) -> float:
        """rho_f U0^2 [Pa]."""
        return self.fluid_density * self.velocity**2

    # -- solid (SI) -> fluid -------------------------------------------------------------------
    def position_to_fluid(self, x_si: np.ndarray) -> np.ndarray:
        return np.asarray(x_si) / self.length

    def velocity_to_fluid(self, v_si: np.ndarray) -> np.ndarray:
        return np.asarray(v_si) / self.velocity

    def volume_to_fluid(self, v_si: np.ndarray | float) -> np.ndarray | float:
        return np.asarray(v_si) / self.length**3

    def time_to_fluid(self, t_si: float) -> float:
        return t_si / self.time

    # -- fluid -> solid (SI) -------------------------------------------------------------------
    def position_to_solid(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x) * self.length

    def time_to_solid(self, t: float) -> float:
        return t * self.time

    def load_to_solid(self, marker_force: np.ndarray, marker_volume: np.ndarray) -> np.ndarray:
        """Load per unit volume b [N/m^3] from the fluid's force on each marker.

        ``marker_force`` is the non-dimensional force the fluid exerts on the marker (per unit
        fluid density, the FORCES message), ``marker_volume`` the marker's non-dimensional
        volume: b = f* F / dV (4.11-4.12).
        """
        dv = np.asarray(marker_volume, dtype=float)
        return self.force_density * np.asarray(marker_force) / dv[:, None]

    def force_to_newton(self, force: np.ndarray) -> np.ndarray:
        """A non-dimensional force (per unit fluid density) in newtons: rho_f U0^2 L0^2 F."""
        return self.stress * self.length**2 * np.asarray(force)

    def interface_stress(self, marker_force: np.ndarray, spacing: float) -> np.ndarray:
        """Stress at the interface carried by a surface marker (5.7) [Pa].

        ``marker_force`` is the marker's non-dimensional force (F dx^3 in the thesis's notation),
        ``spacing`` the non-dimensional dx: tau = rho_f U0^2 F dx^3 / dx^2.
        """
        return self.stress * np.asarray(marker_force) / spacing**2


def similarity_groups(reynolds: float, youngs_modulus: float, solid_density: float,
                      velocity: float, fluid_density: float, length: float,
                      fracture_energy: float | None = None,
                      damping: float | None = None) -> dict[str, float]:
    """The groups that fix a coupled solution (4.16 and the two the solid adds).

    Re; Phi2 = E / (rho_s U0^2); Phi3 = rho_f / rho_s (4.16); and, since the critical stretch
    s0 ~ sqrt(G0 / (E delta)) and the damping time rho_s / c must scale too,
    PhiG = G0 / (rho_s U0^2 L0) and Phic = c L0 / (rho_s U0).
    """
    groups = {
        "Re": float(reynolds),
        "Phi2": youngs_modulus / (solid_density * velocity**2),
        "Phi3": fluid_density / solid_density,
    }
    if fracture_energy is not None:
        groups["PhiG"] = fracture_energy / (solid_density * velocity**2 * length)
    if damping is not None:
        groups["Phic"] = damping * length / (solid_density * velocity)
    return groups


def similar_material(youngs_modulus: float, solid_density: float, fracture_energy: float,
                     damping: float, velocity: float, new_velocity: float) -> dict[str, float]:
    """The solid that keeps every group of :func:`similarity_groups` at another velocity U0.

    At fixed L0, rho_f, rho_s and Re: E and G0 scale with U0^2, c with U0. (The thesis's Table
    4.2 keeps E/U0^2 but prints G0 = 132.1 J/m^2, ten times what PhiG asks for (13.2), and keeps
    c = 1000 kg/(m^3 s) where Phic asks for 1e5: see ``erosim similar``.)
    """
    ratio = new_velocity / velocity
    return {"youngs_modulus": youngs_modulus * ratio**2, "density": solid_density,
            "fracture_energy": fracture_energy * ratio**2, "damping": damping * ratio,
            "velocity": new_velocity}
