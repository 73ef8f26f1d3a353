"""Pure peridynamics charts: solid integrator and step fraction, horizon ratio, the step and
damping stability maps, cost against the number of particles."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from peridynamics.body import Body
from peridynamics.cases import relax_shear_plate, shear_plate, thesis_material
from peridynamics.material import PMBMaterial
from peridynamics.solid import InstabilityError, Solid
from peridynamics.stability import critical_time_step

from . import charts
from .analysis import fit_power_law, growth_over_run, run_outcome

__all__ = ["horizon_ratio", "particle_scaling", "solid_damping_map", "solid_step",
           "solid_step_map"]

Say = Callable[[str], None]
TRACTION = 0.01  # Pa on the top layer (README's shear plate): linear, gamma = 5e-4


def _top_history(material: PMBMaterial, integrator: str, safety: float, samples: int,
                 sample_dt: float, layers: int, width: int) -> tuple[np.ndarray, float, float]:
    """Mean top displacement of a plane-strain shear plate under a suddenly applied traction,
    sampled every ``sample_dt`` [s]; returns (history, wall seconds, dt / critical step)."""
    crit = shear_plate(material, layers, width=width, integrator=integrator).critical_time_step
    solid = shear_plate(material, layers, width=width, integrator=integrator,
                        safety_factor=safety, threads=1)
    top = solid.body.layer(-1)
    loads = np.zeros((solid.n_particles, 3))
    loads[top, 0] = TRACTION / material.spacing
    solid.set_loads(loads)
    history = np.zeros(samples)
    wall = math.inf
    for _ in range(2):  # the second run is timed warm (compiled kernels); best of the two
        again = shear_plate(material, layers, width=width, integrator=integrator,
                            safety_factor=safety, threads=1)
        again.set_loads(loads)
        t0 = time.perf_counter()
        substeps = 0
        for k in range(samples):
            substeps += again.advance(sample_dt)
            history[k] = again.displacement[top, 0].mean()
        wall = min(wall, time.perf_counter() - t0)
    return history, wall, (samples * sample_dt / substeps) / crit


def solid_step(out: Path, quick: bool, say: Say) -> dict[str, Any]:
    """Velocity-Verlet and RK3 at step fractions of the bound, against a fine RK3 run."""
    layers, width = 12, 40
    mat = thesis_material(2.0, "plane_strain", "lattice")
    h = layers * mat.spacing
    period = 4 * h / math.sqrt(mat.shear_modulus / mat.density)  # fundamental shear mode
    samples = 60
    sample_dt = 2 * period / samples  # two periods of the undamped plate
    fractions = (0.25, 0.5, 0.9) if quick else (0.1, 0.25, 0.5, 0.75, 0.9, 1.0)
    reference, _, _ = _top_history(mat, "rk3", 0.02, samples, sample_dt, layers, width)
    scale = np.abs(reference).max()
    points = []
    for integrator in ("verlet", "rk3"):
        for f in fractions:
            hist, wall, ratio = _top_history(mat, integrator, f, samples, sample_dt, layers,
                                             width)
            error = float(np.abs(hist - reference).max() / scale)
            points.append({"integrator": integrator, "safety_factor": f, "dt_over_bound": ratio,
                           "cost": wall / (samples * sample_dt), "error": error,
                           "label": f"{f:g}"})
            say(f"solid step: {integrator} safety {f:g}: error {error:.2e}, "
                f"{points[-1]['cost']:.3g} core-s per simulated s")
    fig, (ax,) = charts.figure()
    front = charts.pareto_chart(
        ax, points, "integrator", "label", "cost [core-s per simulated s of the solid]",
        "max |u_top - u_ref| / max |u_ref|",
        f"solid integrator and step fraction (labels): plane-strain plate, {layers} layers, "
        "m = 2,\nundamped, 2 periods; reference RK3 at 0.02 of its bound")
    charts.save(fig, out / "speed_solid_step.png")
    return {"case": f"plane-strain shear plate, {layers} free + 2 anchored layers, {width} "
            f"wide, thesis material, m = 2, lattice calibration, traction {TRACTION} Pa, "
            "undamped, two fundamental periods", "reference": "rk3, safety_factor 0.02",
            "points": points, "pareto": [points[i]["label"] + " " + points[i]["integrator"]
                                         for i in front]}


def _plate_step_cost(material: PMBMaterial, shape=(16, 16, 14)) -> tuple[float, float, int]:
    """Wall seconds per step of a 3D plate (Verlet, damping 1000, one thread), its default
    step (0.9 of the bound) [s] and its bond count: the cost of a horizon ratio."""
    solid = _moving_plate(material, shape)
    best = _seconds_per_step(solid, min_steps=20, rounds=5)
    return best, solid.time_step, int(solid.bonds.n_bonds)


def _moving_plate(material: PMBMaterial, shape: tuple[int, int, int]) -> Solid:
    """A 3D plate (2 anchored layers, damping 1000, one thread) in a small random motion (at
    rest the energy check would see only round-off), compiled and warm."""
    body = Body.box(shape, material.spacing, periodic=(True, True, False), anchored_layers=2)
    solid = Solid(body, material, damping=1000.0, threads=1)
    rng = np.random.default_rng(0)
    solid.set_state(velocity=1e-6 * material.wave_speed
                    * rng.standard_normal((body.n_particles, 3)))
    solid.step()
    return solid


def _seconds_per_step(solid: Solid, min_steps: int, rounds: int) -> float:
    """Wall seconds per step, the best of ``rounds`` (the cores are shared), each of about
    1e7 bond updates."""
    steps = max(min_steps, int(1e7 / solid.bonds.n_bonds))
    best = math.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(steps):
            solid.step()
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def horizon_ratio(out: Path, quick: bool, say: Say) -> dict[str, Any]:
    """m = 2, 3, 4 against the static shear solution tau h / G (relaxed 3D plate); cost: a
    16 x 16 x 14 plate at the default step."""
    layers = (12,) if quick else (12, 24, 48)
    points = []
    for m in (2, 3, 4):
        # one timing per m: the calibrations share the lattice (same bonds), only c0 and
        # so the step differ
        per_step, _, bonds = _plate_step_cost(thesis_material(float(m), "3d", "lattice"))
        for calibration in ("lattice", "continuum"):
            mat = thesis_material(float(m), "3d", calibration)
            probe = Solid(Body.box((4, 4, 4), mat.spacing), mat, damping=1000.0)
            cost = per_step / (0.9 * probe.critical_time_step)
            for n in layers:
                t0 = time.perf_counter()
                u, _ = relax_shear_plate(mat, TRACTION, n, tolerance=1e-7)
                wall = time.perf_counter() - t0
                exact = TRACTION * n * mat.spacing / mat.shear_modulus
                points.append({"m": m, "layers": n, "calibration": calibration,
                               "series": f"{calibration}, {n} layers",
                               "ratio": u / exact, "error": abs(u / exact - 1),
                               "cost": cost, "bonds_16x16x14": bonds, "relax_wall_s": wall,
                               "label": f"m={m}"})
                say(f"horizon: m = {m}, {n} layers, {calibration}: u/u_exact = {u / exact:.4f}; "
                    f"{cost:.3g} core-s per simulated s (16 x 16 x 14 plate)")
    fig, (ax,) = charts.figure()
    charts.pareto_chart(ax, points, "series", "label",
                        "cost [core-s per simulated s], 16 x 16 x 14 plate, Verlet",
                        "|u_top / (tau h / G) - 1|",
                        "horizon ratio m: relaxed 3D shear plate (periodic in-plane)\n"
                        "against tau h / G; thesis material")
    charts.save(fig, out / "speed_horizon.png")
    return {"case": "3D shear plate relaxed to rest (peridynamics.cases.relax_shear_plate), "
            "traction 0.01 Pa; exact: tau h / G; cost: a 16 x 16 x 14 plate (2 anchored), "
            "Verlet at 0.9 of the bound, damping 1000, one thread", "points": points}


#: the independent verdict of the step and damping maps (the solid's own check is not asked):
#: a run is stable when its energy E = KE + U stays below PEAK_ENERGY_GROWTH x its initial
#: value at every step, its largest E over the last quarter of the run is at most
#: LATE_ENERGY_GROWTH x that of the first quarter, and no bond broke (the seeded velocities,
#: 1e-9 of the wave speed, strain the bonds by about 1e-9, far below s0 ~ 1e-2). Measured on
#: the stable points: the energy at the steps swings up to 4x its initial value just below the
#: bound (Verlet at 0.98: peak 3.97, last quarter / first 1.03); a damped run decays (below 1)
PEAK_ENERGY_GROWTH = 100.0
LATE_ENERGY_GROWTH = 10.0


def _unstable_block(integrator: str, ratio: float, damping: float = 0.0,
                    steps: int = 1000, damping_scheme: str = "explicit"
                    ) -> Callable[[], dict[str, Any]]:
    """A periodic 2D block from seeded random velocities at ``ratio`` x the undamped bound;
    its energy is recorded every step (the independent measure of the maps)."""
    mat = thesis_material(2.0, "plane_strain", "lattice")
    body = Body.box((12, 12), mat.spacing, periodic=(True, True, False))

    def run() -> dict[str, Any]:
        probe = Solid(body, mat, integrator=integrator)
        crit = probe.critical_time_step
        solid = Solid(body, mat, integrator=integrator, time_step=ratio * crit,
                      force_time_step=True, damping=damping, threads=1,
                      damping_scheme=damping_scheme)
        rng = np.random.default_rng(0)
        v0 = 1e-9 * mat.wave_speed * rng.standard_normal((body.n_particles, 3))
        v0[:, 2] = 0.0
        solid.set_state(velocity=v0)
        e0 = solid.initial_energy
        energy = np.zeros(steps)
        for k in range(steps):
            solid.step()
            energy[k] = solid.kinetic_energy() + solid.strain_energy
        e = energy[-1]
        return {"energy_growth": float(e / e0) if math.isfinite(e) else math.inf,
                "peak_energy_growth": float(np.max(energy) / e0)
                if np.isfinite(energy).all() else math.inf,
                "late_over_early": growth_over_run(energy),
                "bonds_broken": int(solid.bonds_broken),
                "damped_bound_over_undamped": solid.critical_time_step / crit}
    return run


def _energy_bounded(metrics: dict[str, Any]) -> str | None:
    """Why a run that ended normally is unstable by the independent measure, or None."""
    peak, late = metrics["peak_energy_growth"], metrics["late_over_early"]
    if not math.isfinite(peak) or peak > PEAK_ENERGY_GROWTH:
        return f"energy grew {peak:.3g}x (peak over the run) without an InstabilityError"
    if late > LATE_ENERGY_GROWTH:
        return (f"energy over the last quarter {late:.3g}x that of the first, without an "
                "InstabilityError")
    if metrics["bonds_broken"]:
        return (f"{metrics['bonds_broken']} bonds broke under a 1e-9 perturbation without an "
                "InstabilityError")
    return None


def solid_step_map(out: Path, quick: bool, say: Say) -> dict[str, Any]:
    """Solid step over its bound: stable / InstabilityError / undetected."""
    ratios = (0.5, 0.9, 1.05, 1.5, 3.0) if quick else \
        (0.5, 0.9, 0.98, 1.0, 1.02, 1.05, 1.1, 1.3, 1.5, 2.0, 3.0)
    points = []
    for integrator in ("verlet", "rk3"):
        for r in ratios:
            o = run_outcome(_unstable_block(integrator, r), (InstabilityError,), _energy_bounded)
            points.append({"integrator": integrator, "dt_over_bound": r, **o.as_dict()})
            say(f"solid step map: {integrator} dt = {r:g} x bound: {o.status}")
    fig, (ax,) = charts.figure(height=3.0, width=7.0)
    charts.stability_chart(ax, points, "dt_over_bound", "integrator",
                           "solid time step / computed stability bound [-]", "integrator",
                           "solid step over its bound: periodic 12 x 12 block, m = 2, "
                           "1000 steps", bound=1.0, bound_label="computed bound")
    charts.save(fig, out / "stability_solid_step.png")
    return {"case": "periodic 12 x 12 plane-strain block, m = 2, seeded random velocities, "
            "1000 steps, force_time_step=True", "points": points}


def solid_damping_map(out: Path, quick: bool, say: Say) -> dict[str, Any]:
    """Damping c of 4.7 at a fixed step (a fraction of the undamped bound), integrated
    explicitly and split from the step."""
    cs = (0.0, 1e3, 1e5, 1e6, 1e7) if quick else (0.0, 1e3, 1e4, 1e5, 3e5, 1e6, 3e6, 1e7, 3e7)
    ratios = (0.9,) if quick else (0.5, 0.9)
    points = []
    for scheme in ("explicit", "split"):
        for r in ratios:
            for c in cs:
                o = run_outcome(_unstable_block("verlet", r, damping=c, steps=500,
                                                damping_scheme=scheme),
                                (InstabilityError,), _energy_bounded)
                points.append({"damping": c, "dt_over_undamped_bound": r,
                               "damping_scheme": scheme,
                               "row": f"{scheme}, dt = {r:g} x undamped",
                               **o.as_dict()})
                say(f"damping map: {scheme}, c = {c:g}, dt = {r:g} x undamped bound: "
                    f"{o.status}")
    fig, (ax,) = charts.figure(height=3.0, width=8.0)
    shown = [dict(p, damping=max(p["damping"], 100.0)) for p in points]  # c = 0 at 1e2
    charts.stability_chart(ax, shown, "damping", "row",
                           "damping c of eq. 4.7 [kg/(m^3 s)] (c = 0 drawn at 1e2)", "",
                           "Verlet at a fixed step: explicit damping, and split")
    charts.save(fig, out / "stability_damping.png")
    mat = thesis_material(2.0, "plane_strain", "lattice")
    probe = Solid(Body.box((12, 12), mat.spacing, periodic=(True, True, False)), mat)
    bound = {f"{c:g}": critical_time_step(probe.omega_max, "verlet", 2 * c / mat.density)
             / probe.critical_time_step for c in cs}
    return {"case": "as the step map; Verlet; the damping c (v - v_avg) with rho_s = 5000, "
            "explicit (damping_scheme = 'explicit') and split from the step ('split')",
            "damped_bound_over_undamped": bound, "points": points}


def particle_scaling(out: Path, quick: bool, say: Say) -> dict[str, Any]:
    """Cost of a Verlet step (one thread) against the number of particles."""
    sizes = (8, 16, 32, 48) if quick else (8, 16, 24, 32, 48, 64, 96)
    mat = thesis_material(2.0, "3d", "lattice")
    rows = []
    for n in sizes:
        solid = _moving_plate(mat, (n, n, 8))
        per_step = _seconds_per_step(solid, min_steps=30, rounds=3)
        rows.append({"particles": solid.n_particles, "bonds": int(solid.bonds.n_bonds),
                     "seconds_per_step": per_step})
        say(f"particle scaling: {solid.n_particles} particles: {per_step * 1e3:.3g} ms per step")
    p, a = fit_power_law([r["particles"] for r in rows], [r["seconds_per_step"] for r in rows])
    return {"case": "3D box n x n x 8 (2 anchored), m = 2, Verlet, damping 1000, one thread",
            "rows": rows, "exponent": p, "prefactor": a}
