"""Every unit conversion between the non-dimensional fluid and the dimensional solid.

The fluid runs in units of L0 (length), U0 (velocity), T0 = L0/U0 (time) and rho_f (density);
the solid in SI. Thesis section 4.1.3-4.2:

- lengths x = X / L0 (4.13), velocities u = V / U0, times t = T / T0;
- the force density scale f* = rho_f U0^2 / L0 (4.11-4.12): a non-dimensional force per unit
  volume f becomes b = f* f [N/m^3];
- forces F rho_f U0^2 L0^2 [N] and stresses sigma rho_f U0^2 [Pa];
- the stress at the interface carried by a particle (5.7): its load per unit volume b times its
  volume over the face it shows the fluid, tau = b dx [Pa] (:func:`load_to_stress`);
- the similarity groups (4.16): Re = rho_f U0 L0 / mu, Phi2 = E / (rho_s U0^2),
  Phi3 = rho_f / rho_s, and the two the solid adds (:func:`similarity_groups`).

A :class:`Scaling` comes from a scene's ``[units]`` (:meth:`Scaling.from_units`) or from the
scales a history recorded (:meth:`Scaling.from_history_attrs`). Nothing else in erosim converts
units.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Scaling", "damping_from_number", "load_to_stress", "similar_material",
           "similarity_groups"]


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

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def from_units(cls, units: Mapping[str, Any]) -> Scaling:
        """The scales of a scene's ``[units]`` section (``length``, ``velocity``,
        ``fluid_density``)."""
        return cls(float(units["length"]), float(units["velocity"]),
                   float(units["fluid_density"]))

    @classmethod
    def from_history_attrs(cls, attrs: Mapping[str, Any],
                           units: Mapping[str, Any] | None = None) -> Scaling:
        """The scales a history recorded (``static`` attributes ``L0``, ``U0``, ``rho_f``).

        Parameters
        ----------
        attrs : mapping
            ``history.h5``'s ``/static`` attributes.
        units : mapping, optional
            A scene's ``[units]`` for the scales the history lacks (default: the scene the
            history recorded in its ``scene`` attribute).
        """
        if units is None and not all(k in attrs for k in ("L0", "U0", "rho_f")):
            scene = attrs["scene"]
            units = (json.loads(scene) if isinstance(scene, (str, bytes)) else scene)["units"]
        return cls(float(attrs["L0"] if "L0" in attrs else units["length"]),
                   float(attrs["U0"] if "U0" in attrs else units["velocity"]),
                   float(attrs["rho_f"] if "rho_f" in attrs else units["fluid_density"]))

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
        """rho_f U0^2 [Pa]: the fluid's stress scale."""
        return self.inertial_stress(self.fluid_density)

    def inertial_stress(self, density: float) -> float:
        """density U0^2 [Pa] (twice the dynamic pressure); with the solid's density, the stress
        scale of Phi2 (4.16)."""
        return density * self.velocity**2

    # -- solid (SI) -> fluid -------------------------------------------------------------------
    def position_to_fluid(self, x_si: np.ndarray | float) -> np.ndarray:
        """A length or position [m] in L0."""
        return np.asarray(x_si) / self.length

    def velocity_to_fluid(self, v_si: np.ndarray | float) -> np.ndarray:
        """A velocity [m/s] in U0."""
        return np.asarray(v_si) / self.velocity

    def volume_to_fluid(self, v_si: np.ndarray | float) -> np.ndarray:
        """A volume [m^3] in L0^3."""
        return np.asarray(v_si) / self.length**3

    def time_to_fluid(self, t_si: np.ndarray | float) -> np.ndarray:
        """A time [s] in T0."""
        return np.asarray(t_si) / self.time

    # -- fluid -> solid (SI) -------------------------------------------------------------------
    def position_to_solid(self, x: np.ndarray | float) -> np.ndarray:
        """A length or position in L0, in metres."""
        return np.asarray(x) * self.length

    def velocity_to_solid(self, v: np.ndarray | float) -> np.ndarray:
        """A velocity in U0, in m/s."""
        return np.asarray(v) * self.velocity

    def time_to_solid(self, t: np.ndarray | float) -> np.ndarray | float:
        """A time in T0, in seconds."""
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


def load_to_stress(load: np.ndarray, spacing: float) -> np.ndarray:
    """Stress [Pa] at the interface carried by a particle (5.7): tau = b dx.

    ``load`` is the particle's load per unit volume b [N/m^3], ``spacing`` the lattice
    spacing dx [m]: the load times the particle's volume dx^3 over the face dx^2 it shows the
    fluid.
    """
    return np.asarray(load) * spacing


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


def damping_from_number(damping_number: float, solid_density: float, velocity: float,
                        length: float) -> float:
    """c [kg/(m^3 s)] of the damping number Phic = c L0 / (rho_s U0): c = Phic rho_s U0 / L0."""
    return damping_number * solid_density * velocity / length


def similar_material(youngs_modulus: float, solid_density: float, fracture_energy: float,
                     damping: float, velocity: float, new_velocity: float,
                     background_damping: float | None = None) -> dict[str, float]:
    """The solid that keeps every group of :func:`similarity_groups` at another velocity U0.

    At fixed L0, rho_f, rho_s and Re: E and G0 scale with U0^2, the damping c (and the
    absolute ``background_damping``, when given) with U0. (The thesis's Table 4.2 keeps E/U0^2
    but prints G0 = 132.1 J/m^2, ten times what PhiG asks for (13.2), and keeps
    c = 1000 kg/(m^3 s) where Phic asks for 1e5: see ``erosim similar``.)
    """
    ratio = new_velocity / velocity
    out = {"youngs_modulus": youngs_modulus * ratio**2, "density": solid_density,
           "fracture_energy": fracture_energy * ratio**2, "damping": damping * ratio,
           "velocity": new_velocity}
    if background_damping is not None:
        out["background_damping"] = background_damping * ratio
    return out
