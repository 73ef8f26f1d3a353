"""Shared case builders for the verification tests and the benchmarks.

Both use these, so they measure the same simulations. Units SI; the thesis's material
(Table 4.1: E = 50 Pa, rho_s = 5000 kg/m^3, G0 = 1.32e-3 J/m^2, dx = 1.04e-3 m) is the default.
"""

from __future__ import annotations

import math

import numpy as np

from .body import Body
from .material import PMBMaterial, lattice_offsets, partial_volume_factor
from .solid import InstabilityError, Solid

__all__ = [
    "DAMPING_PHIC_1000",
    "THESIS",
    "damping_plate",
    "measure_stability_limit",
    "relative_motion_decay",
    "relax_shear_plate",
    "separation_work",
    "shear_chain_displacement",
    "shear_plate",
    "thesis_material",
    "thesis_plate_material",
    "vibrating",
]

#: Table 4.1 of the thesis (solid), with the lattice spacing 1.04e-2 L0, L0 = 0.1 m.
THESIS = {
    "youngs_modulus": 50.0,
    "density": 5000.0,
    "fracture_energy": 1.32e-3,
    "spacing": 1.04e-3,
    "damping": 1000.0,
}


def thesis_material(
    horizon_ratio: float = 2.0,
    dimension: str = "3d",
    calibration: str = "lattice",
    thickness: float | None = None,
    fracture_energy: float | None = None,
) -> PMBMaterial:
    """The thesis's PMB material with a chosen m, dimension and calibration."""
    return PMBMaterial(
        THESIS["youngs_modulus"],
        THESIS["density"],
        THESIS["fracture_energy"] if fracture_energy is None else fracture_energy,
        THESIS["spacing"],
        horizon_ratio,
        dimension,
        thickness,
        calibration,
    )


def shear_plate(
    material: PMBMaterial,
    free_layers: int = 12,
    width: int | None = None,
    anchored_layers: int = 2,
    **solid_options,
) -> Solid:
    """A plate periodic in-plane, ``anchored_layers`` fixed layers under ``free_layers``.

    3D: layers along z, periodic x and y. 2D: layers along y, periodic x.
    """
    m = material.horizon_ratio
    w = width or 2 * math.floor(m + 0.5) + 1
    n = free_layers + anchored_layers
    if material.dimension == "3d":
        body = Body.box(
            (w, w, n),
            material.spacing,
            periodic=(True, True, False),
            anchored_layers=anchored_layers,
        )
    else:
        body = Body.box(
            (w, n), material.spacing, periodic=(True, False, False), anchored_layers=anchored_layers
        )
    return Solid(body, material, **solid_options)


def relax_shear_plate(
    material: PMBMaterial,
    traction: float,
    free_layers: int = 12,
    tolerance: float = 1e-7,
    max_steps: int = 20000,
    anchored_layers: int = 2,
) -> tuple[float, Solid]:
    """Static top displacement [m] of ``shear_plate`` under a tangential traction [Pa] in x.

    The traction acts on the top layer as the load per unit volume tau / dx. The steady state is
    reached by dynamic relaxation: an absolute damping c_b = 2 rho_s omega_1 (critical for the
    fundamental shear mode omega_1 = pi c_s / (2 h)); stops when the mean top displacement
    changes by less than ``tolerance`` (relative) over 100 steps.
    """
    h = free_layers * material.spacing
    cs = math.sqrt(material.shear_modulus / material.density)
    cb = 2.0 * material.density * (0.5 * math.pi * cs / h)
    solid = shear_plate(
        material, free_layers, anchored_layers=anchored_layers, background_damping=cb
    )
    top = solid.body.layer(-1)
    loads = np.zeros((solid.n_particles, 3))
    loads[top, 0] = traction / material.spacing
    solid.set_loads(loads)
    last = 0.0
    for _ in range(0, max_steps, 100):
        for _ in range(100):
            solid.step()
        now = float(solid.displacement[top, 0].mean())
        if abs(now - last) <= tolerance * abs(now):
            break
        last = now
    return now, solid


def shear_chain_displacement(
    material: PMBMaterial,
    traction: float,
    free_layers: int = 12,
    anchored_layers: int = 2,
) -> np.ndarray:
    """Static layer displacements [m] of ``shear_plate`` from the linearised lattice (no dynamics).

    A displacement u_k along x that depends only on the layer k gives, to first order, the force
    density sum_d K_d (u_{k+d} - u_k) along x on layer k, with the interlayer stiffness
    K_d = c0 V sum_{n: n_t = d} beta e_x^2 / |xi| over the family offsets n whose component along
    the thickness axis is d (the x-z coupling sums to zero by the n_x -> -n_x symmetry). The
    layered plate is then an exact 1D chain: this solves it with the anchored layers at rest and
    the load tau / dx on the top layer. Includes the lattice's own C44 and the incomplete
    families at the top and next to the anchored layers. Returns u of every layer (bottom first).
    """
    n = lattice_offsets(material.horizon_ratio, material.dimension).astype(np.float64)
    axis = 2 if material.dimension == "3d" else 1
    r = np.sqrt((n * n).sum(axis=1)) * material.spacing
    beta = partial_volume_factor(r, material.horizon, material.spacing)
    ex2 = (n[:, 0] * material.spacing / r) ** 2
    d = n[:, axis].astype(np.int64)
    kd = material.micromodulus * material.particle_volume * beta * ex2 / r
    total = anchored_layers + free_layers
    a = np.zeros((free_layers, free_layers))
    for k in range(anchored_layers, total):
        i = k - anchored_layers
        for dk, kk in zip(d, kd):
            j = k + dk
            if 0 <= j < total:
                a[i, i] -= kk
                if j >= anchored_layers:
                    a[i, j - anchored_layers] += kk
    b = np.zeros(free_layers)
    b[-1] = -traction / material.spacing
    u = np.zeros(total)
    u[anchored_layers:] = np.linalg.solve(a, b)
    return u


def separation_work(
    material: PMBMaterial,
    separation: float | None = None,
    increments: int = 4000,
    width: int | None = None,
) -> tuple[float, float, Solid]:
    """Work [J] to separate the two halves of a block across the plane between two layers.

    The block is periodic in-plane and every particle is anchored: the lower half moves down
    and the upper half up as rigid bodies, so only the bonds that cross the plane stretch. The
    work is the solver's own anchor work (trapezoid of -V f . du over the steps), integrated
    until every crossing bond has broken. Returns (work, plane area, solid).
    """
    m = material.horizon_ratio
    r = math.floor(m + 0.5)
    w = width or 2 * r + 1
    nz = 2 * (r + 1)
    if material.dimension == "3d":
        body = Body.box((w, w, nz), material.spacing, periodic=(True, True, False))
        area = (w * material.spacing) ** 2
    else:
        body = Body.box((w, nz), material.spacing, periodic=(True, False, False))
        area = w * material.spacing * material.thickness
    body.anchored[:] = True
    solid = Solid(body, material)
    axis = body.thickness_axis
    upper = body.lattice_index[:, axis] >= nz // 2
    # the last crossing bond (|n|^2 largest, normal component 1) breaks near d = s0 |xi|^2/dx
    d_total = separation or 1.2 * material.critical_stretch * (m + 0.5) ** 2 * material.spacing
    speed = d_total / (increments * solid.time_step)
    v = np.zeros(3)
    v[axis] = 0.5 * speed
    solid.set_prescribed_velocity(v, upper)
    solid.set_prescribed_velocity(-v, ~upper)
    for _ in range(increments):
        solid.step()
    return solid.anchor_work, area, solid


def measure_stability_limit(
    material: PMBMaterial,
    integrator: str,
    shape=(8, 8, 8),
    steps: int = 1000,
    growth: float = 100.0,
    iterations: int = 9,
    bracket: tuple[float, float] = (0.8, 1.25),
    seed: int = 0,
) -> tuple[float, float]:
    """Largest stable step by bisection: (measured limit, computed critical step) [s].

    A fully periodic block (no surface, every mode of the lattice that the block's wave
    numbers reach) starts from small seeded random velocities; a step is unstable when the
    total energy grows by ``growth`` within ``steps`` steps (or the solver stops on NaN).
    The bisection bracket is ``bracket`` times the computed critical step.
    """
    if material.dimension == "3d":
        body = Body.box(shape, material.spacing, periodic=(True, True, True))
    else:
        body = Body.box(shape[:2], material.spacing, periodic=(True, True, False))
    rng = np.random.default_rng(seed)
    v0 = 1e-9 * material.wave_speed * rng.standard_normal((body.n_particles, 3))
    if body.is_2d:
        v0[:, 2] = 0.0
    probe = Solid(body, material, integrator=integrator)
    crit = probe.critical_time_step

    def stable(dt: float) -> bool:
        s = Solid(
            body,
            material,
            integrator=integrator,
            time_step=dt,
            force_time_step=True,
            energy_growth_limit=math.inf,
            check_interval=steps,
        )
        s.set_state(velocity=v0)
        e0 = s.initial_energy
        try:
            for _ in range(steps):
                s.step()
        except InstabilityError:
            return False
        e = s.kinetic_energy() + s.strain_energy
        return math.isfinite(e) and e < growth * e0

    lo, hi = bracket[0] * crit, bracket[1] * crit
    if not stable(lo) or stable(hi):
        raise RuntimeError(f"stability limit of {integrator} outside {bracket} x {crit:.6g} s")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo, crit


def shear_plate_table(
    horizon_ratios=(2, 3, 4),
    free_layers=(12, 24, 48, 96),
    dimensions=("3d", "plane_strain"),
    traction: float = 0.01,
) -> list[dict]:
    """u_top / (tau h / G) of the relaxed shear plate for both calibrations (README table).

    Each row: dimension, m, layers, the lattice's C44 / G, and per calibration the relaxed
    solver's ratio and the linearised chain's (``shear_chain_displacement``).
    """
    rows = []
    for dimension in dimensions:
        for m in horizon_ratios:
            for layers in free_layers:
                row = {"dimension": dimension, "m": m, "layers": layers}
                for calibration in ("lattice", "continuum"):
                    mat = thesis_material(m, dimension, calibration)
                    ref = traction * layers * mat.spacing / mat.shear_modulus
                    u, _ = relax_shear_plate(mat, traction, layers, tolerance=1e-9, max_steps=10**6)
                    row[calibration] = u / ref
                    row[calibration + "_chain"] = (
                        shear_chain_displacement(mat, traction, layers)[-1] / ref
                    )
                rows.append(row)
    return rows


if __name__ == "__main__":  # python -m peridynamics.cases: the shear table of the README
    print("| dimension | m | free layers | lattice | (chain) | continuum | (chain) |")
    print("|---|---|---|---|---|---|---|")
    for r in shear_plate_table():
        print(
            f"| {r['dimension']} | {r['m']} | {r['layers']} | {r['lattice']:.4f} | "
            f"({r['lattice_chain']:.4f}) | {r['continuum']:.4f} | ({r['continuum_chain']:.4f}) |",
            flush=True,
        )


#: Phic = 1000 (c L0 / (rho_s U0)) at the thesis's scales L0 = 0.1 m, U0 = 0.5 m/s, in SI
DAMPING_PHIC_1000 = 1000.0 * THESIS["density"] * 0.5 / 0.1


def thesis_plate_material(youngs_modulus: float = THESIS["youngs_modulus"]) -> PMBMaterial:
    """The thesis's material (rho_s, spacing) at m = 2 with a fracture energy no run reaches
    (1e3 J/m^2): the damping's checks, where no bond may break."""
    return PMBMaterial(youngs_modulus=youngs_modulus, density=THESIS["density"],
                       fracture_energy=1e3, spacing=THESIS["spacing"], horizon_ratio=2.0)


def damping_plate(c: float, scheme: str, dt: float | None = None, cb: float = 0.0,
                  mat: PMBMaterial | None = None) -> Solid:
    """The damping's plate: 6 x 6 x 14 of :func:`thesis_plate_material`, periodic in x and y,
    2 anchored layers; damping ``c`` by ``scheme`` ('explicit' or 'split'), background damping
    ``cb``, at the step ``dt`` (default: the solver's own)."""
    body = Body.box((6, 6, 14), THESIS["spacing"], periodic=(True, True, False),
                    anchored_layers=2)
    return Solid(body, mat or thesis_plate_material(), damping=c, background_damping=cb,
                 damping_scheme=scheme, time_step=dt, force_time_step=dt is not None,
                 threads=1)


def vibrating(solid: Solid) -> np.ndarray:
    """A start for :func:`damping_plate`: a shear mode and a seeded rough field on top (every
    wavelength), the anchored layers at rest."""
    z = solid.reference_positions[:, 2]
    v = np.zeros((solid.n_particles, 3))
    v[:, 0] = 1e-3 * np.sin(np.pi * (z - z.min()) / (2 * (z.max() - z.min())))
    v[:, 1] = 2e-4 * np.random.default_rng(1).standard_normal(solid.n_particles)
    v[solid.anchored] = 0.0
    return v


def relative_motion_decay(c: float, dt: float, steps: int, length: int = 16) -> tuple[float, float]:
    """A long wave of relative motion, v_y = sin(2 pi x / L) on a periodic ``length`` x 6 x 6
    block (E = 1e-6 Pa: the bonds' force out of it), damped alone (split) for ``steps`` steps
    of ``dt``: (its decay factor, the exact one exp(-c lambda t / rho_s)). W v = m v for this
    wave on a uniform periodic lattice, the family mean m of cos(2 pi xi_x / L); lambda = 1 - m."""
    from .kernels import family_velocity_sum

    spacing, rho = THESIS["spacing"], THESIS["density"]
    body = Body.box((length, 6, 6), spacing, periodic=(True, True, True))
    solid = Solid(body, thesis_plate_material(1e-6), damping=c, damping_scheme="split",
                  time_step=dt, force_time_step=True, threads=1)
    x = solid.reference_positions[:, 0]
    v = np.zeros((solid.n_particles, 3))
    v[:, 1] = np.sin(2 * np.pi * x / (length * spacing))
    b, vsum = solid.bonds, np.zeros_like(v)
    family_velocity_sum(v, solid.volume, b.indptr, b.partner, b.bond, b.chunk_start, b.beta,
                        vsum)
    at = int(np.argmax(v[:, 1]))
    lam = 1.0 - vsum[at, 1] / solid.intact_volume[at] / v[at, 1]
    solid.set_state(velocity=v)
    solid.advance(steps * dt)
    factor = float(solid.velocity[:, 1] @ v[:, 1] / (v[:, 1] @ v[:, 1]))
    return factor, float(np.exp(-c * lam * steps * dt / rho))
