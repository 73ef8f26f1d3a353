"""A scene's ``[solid]`` section made into the solver's objects: the one place that reads it.

Standalone scenes (``erosim-solid``) and coupled scenes (the solid process) share the section's
keys (:data:`peridynamics.scene.SOLID_KEYS`); both build their material and solver here, so
that the same keys mean the same solid in both.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .body import Body
from .material import PMBMaterial
from .solid import Solid

__all__ = ["material_from", "solid_from"]


def material_from(solid: Mapping[str, Any], spacing: float,
                  thickness: float | None = None) -> PMBMaterial:
    """The PMB material of a ``[solid]`` section on a lattice of ``spacing`` [m]
    (``thickness``: the out-of-plane thickness of a 2D plate, default the spacing)."""
    return PMBMaterial(
        youngs_modulus=solid["youngs_modulus"],
        density=solid["density"],
        fracture_energy=solid["fracture_energy"],
        spacing=spacing,
        horizon_ratio=solid["horizon_ratio"],
        dimension=solid["dimension"],
        thickness=thickness,
        calibration=solid["calibration"],
    )


def solid_from(body: Body, material: PMBMaterial, solid: Mapping[str, Any],
               time_step: float | None = None, force_time_step: bool = False) -> Solid:
    """The solver of a ``[solid]`` section (integrator, safety factor, damping, bond pass) for a
    body."""
    return Solid(
        body,
        material,
        integrator=solid["integrator"],
        time_step=time_step,
        safety_factor=solid["safety_factor"],
        force_time_step=force_time_step,
        damping=solid["damping"],
        background_damping=solid["background_damping"],
        bond_kernel=solid["bond_kernel"],
        damping_scheme=solid["damping_scheme"],
        dynamics=solid["dynamics"],
        quasi_static_iterations=solid["quasi_static_iterations"],
        quasi_static_rounds=solid["quasi_static_rounds"],
    )
