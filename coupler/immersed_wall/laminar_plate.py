"""A rigid immersed-boundary plate under laminar channel flow at Re 20, measured against plane
Poiseuille flow on its effective wall: the case and the figures of its steady run.

A plate of 4 cell layers (0 <= z <= h_p = 0.125) on the bottom wall, its markers forcing every
layer, the top wall rigid at z = lz = 1.125; 16 multidirect iterations. Above the plate the
steady flow is plane Poiseuille flow between the top wall and the immersed boundary's effective
wall z_w, fitted by least squares above the kernel's reach. The figures: the profile's error on
that wall, where the wall lies against the top marker layer, the no-slip residual, the box's
momentum balance with the walls' stresses as the solver applies them, and (the plate moving at
u_p) Couette-Poiseuille flow and the velocity the markers see. They are those of
tests/openfoam_case/test_ibm_plate.py, and of ``benchmarks/fluid_checks.py`` that records them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupler.foam.poiseuille import final_state as channel_state
from coupler.foam.records import read_ibm_forces
from coupler.scene import Scene, scene_from_dict

__all__ = ["H_P", "LZ", "RE", "couette_poiseuille", "final_state", "fit_wall",
           "plate_momentum_balance", "plate_scene", "poiseuille_over_plate", "profile",
           "rpb_kernel"]

RE = 20.0
H_P = 0.125
LZ = 1.125


def plate_scene(lz: float = LZ, nz: int = 36, name: str = "ibm-plate-laminar",
                **plate) -> Scene:
    """The laminar plate's scene; ``plate``: further ``[plate]`` keys (``velocity``,
    ``walls``, ``predictor``, ...)."""
    return scene_from_dict({
        "scene": {"name": name},
        "domain": {"lx": 0.25, "ly": 0.125, "lz": lz, "nx": 8, "ny": 4, "nz": nz},
        "flow": {"reynolds_bulk": RE, "initial": "laminar"},
        # Viscous decay time (lz - h_p)^2 / (pi^2 nu) = 2: t = 30 leaves e^-15 of the start.
        "time": {"end_time": 30.0, "max_courant": 0.9, "max_dt": 0.05, "write_interval": 10.0},
        # the momentum balance to 1e-6 in the steady state: the solver's own momentum solve
        # from the previous U (tests/immersed_wall/test_ibm_budget.py says why)
        "plate": {"enabled": True, "height": H_P, "iterations": 16,
                  "initial_guess": "previous", **plate},
    })


def rpb_kernel(r: float) -> float:
    """Roma, Peskin & Berger (1999, J. Comput. Phys. 153) three-point regularized delta kernel."""
    a = abs(r)
    if a <= 0.5:
        return (1 + np.sqrt(1 - 3 * a * a)) / 3
    if a <= 1.5:
        return (5 - 3 * a - np.sqrt(max(0.0, 1 - 3 * (1 - a) ** 2))) / 6
    return 0.0


def final_state(case: str | Path, scene: Scene) -> tuple[np.ndarray, float, np.ndarray]:
    """The velocity field, the driving pressure gradient at the latest written time, and the
    option's per-step force record (time, Fx, Fy, Fz, residual, active)."""
    u, g = channel_state(case, scene.ncells)
    return u, g, read_ibm_forces(Path(case))


def profile(u: np.ndarray, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The cell layers' heights and their plane-mean streamwise velocity."""
    d = scene["domain"]
    ux = u[:, 0].reshape(d["nz"], d["ny"] * d["nx"]).mean(axis=1)
    z = (np.arange(d["nz"]) + 0.5) * scene.cell_size
    return z, ux


def fit_wall(z: np.ndarray, ux: np.ndarray, g: float, nu: float, z_from: float,
             lz: float = LZ) -> float:
    """Least-squares effective wall z_w of u = g/(2 nu) (z - z_w)(lz - z) on z >= z_from."""
    sel = z >= z_from
    a = g / (2 * nu) * (lz - z[sel])
    # u = a z - a z_w: linear in z_w
    return float(np.sum(a * (a * z[sel] - ux[sel])) / np.sum(a * a))


def poiseuille_over_plate(scene: Scene, case: str | Path) -> dict[str, float]:
    """The steady profile above the plate against plane Poiseuille flow on its fitted wall:
    ``z_w``; ``wall_shift_dx``, (z_w - top marker layer) / dx (negative: below it);
    ``profile_error``, the largest deviation over u_c above the kernel's reach (1.5 dx beyond
    the top marker at h_p - dx/2); ``residual``, the option's no-slip residual over U_b after
    the multidirect iterations of the last step; ``force_x``, the force on the plate."""
    u, g, forces = final_state(case, scene)
    dx = scene.cell_size
    z, ux = profile(u, scene)
    z_w = fit_wall(z, ux, g, scene.nu, H_P + dx)
    exact = np.where(z > z_w, g / (2 * scene.nu) * (z - z_w) * (LZ - z), 0.0)
    u_c = g / (2 * scene.nu) * ((LZ - z_w) / 2) ** 2
    above = z >= H_P + dx
    return {"z_w": z_w, "wall_shift_dx": (z_w - (H_P - dx / 2)) / dx,
            "profile_error": float(np.max(np.abs(ux[above] - exact[above])) / u_c),
            "residual": float(forces[-1, 4]), "force_x": float(forces[-1, 1])}


def plate_momentum_balance(scene: Scene, case: str | Path) -> dict[str, float]:
    """The box's x-momentum at the latest written time: the force on the plate and the walls'
    stresses as OpenFOAM's discretisation applies them (nu (U_1 - 0) / (dx/2) per face)
    against G times the fluid's volume above the plate (where meanVelocityForce acts);
    ``imbalance``, (F_plate + walls - driving) / driving; ``force_y``, ``force_z``."""
    u, g, forces = final_state(case, scene)
    d = scene["domain"]
    dx, area = scene.cell_size, d["lx"] * d["ly"]
    ux = u[:, 0].reshape(d["nz"], -1)
    walls = scene.nu * (ux[-1].mean() + ux[0].mean()) / (dx / 2) * area
    driving = g * area * (LZ - H_P)
    body = float(forces[-1, 1])
    return {"plate_force": body, "walls": float(walls), "driving": float(driving),
            "imbalance": float((body + walls - driving) / driving),
            "force_y": float(forces[-1, 2]), "force_z": float(forces[-1, 3])}


def couette_poiseuille(scene: Scene, case: str | Path, z_w: float, u_p: float) -> dict:
    """The plate translating at u_p (its steady run ``case``) against Couette-Poiseuille flow
    on the resting plate's effective wall z_w: ``profile_error``, the largest deviation above
    the kernel's reach over the largest velocity; ``marker_velocity``, the velocity the Roma
    kernel interpolates to each marker layer, lowest first (cells below z = 0 do not exist);
    ``residual``, the option's no-slip residual of the last step."""
    u, g, forces = final_state(case, scene)
    z, ux = profile(u, scene)
    dx = scene.cell_size
    exact = u_p * (LZ - z) / (LZ - z_w) + g / (2 * scene.nu) * (z - z_w) * (LZ - z)
    above = z >= H_P + dx
    at_markers = [float(np.array([rpb_kernel(j - k) for j in range(len(z))]) @ ux)
                  for k in range(round(H_P / dx))]
    return {"profile_error": float(np.max(np.abs(ux[above] - exact[above])) / np.max(ux)),
            "marker_velocity": at_markers, "residual": float(forces[-1, 4])}
