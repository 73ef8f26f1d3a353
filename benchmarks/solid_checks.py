"""The peridynamics and split-damping checks of docs/results.md, measured: the figures its
tests assert on.

Each check runs the case of its test (tests/peridynamics/) with the same library functions:
the case builders of :mod:`peridynamics.cases` where the test uses them, and where a test's
set-up lives only inside the test, the same case written here with a comment naming the test.
The checks' numbers go to benchmarks/results/solid_checks.json, each with what it is and its
wall time; docs/results.md's "peridynamics-checks" and "split-damping-checks" blocks are
rendered from it (benchmarks/results_blocks/solid.py, damping.py). Not measured here, read by
the blocks from their own records: the stability limits and the thesis plate's bond rate
(peridynamics_stability.json, peridynamics.json: ``python benchmarks/bench_peridynamics.py
[--stability]``), the coupled window with either bond pass (nonmatching_kernels.json), and the
split damping's cost, order and damping map (damping_cost.json, damping_order.json,
bench/damping/bench.json).

Usage::

    python benchmarks/solid_checks.py    # every check, one line each; writes the record
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from check_records import machine, measure_each, write_record

from peridynamics import kernels as K
from peridynamics.body import Body
from peridynamics.cases import (
    DAMPING_PHIC_1000,
    THESIS,
    damping_plate,
    relative_motion_decay,
    relax_shear_plate,
    separation_work,
    shear_chain_displacement,
    thesis_material,
    vibrating,
)
from peridynamics.elastic_constants import (
    continuum_energy,
    energy_density_of_strain,
    isotropic_stretch_energy,
    lattice_poisson_ratio,
    lattice_shear_modulus,
    lattice_sum_energy,
)
from peridynamics.material import (
    PMBMaterial,
    lattice_energy_ratios,
)
from peridynamics.neighbours import build_bonds
from peridynamics.output import load_state, save_state
from peridynamics.solid import InstabilityError, Solid
from peridynamics.stencil import StencilBonds

OUT = Path(__file__).resolve().parent / "results" / "solid_checks.json"
COMMAND = "python benchmarks/solid_checks.py"
STRETCH = 1e-4  # test_peridynamics_elasticity.py's STRETCH, far below s0
TAU = 0.01  # Pa, test_peridynamics_elasticity.py's TAU: shear strain 5e-4, linear response
DIMENSIONS = ("3d", "plane_stress", "plane_strain")


def lattice_ratios() -> dict:
    """test_peridynamics_material.py: the lattice-sum / continuum ratios, 3D, m = 2, 3, 4."""
    ratios = {m: lattice_energy_ratios(m, "3d") for m in (2, 3, 4)}
    return {"what": "lattice-sum / continuum energy of the 3D lattice (bulk and fracture) at "
                    "m = 2, 3, 4 (material.lattice_energy_ratios)",
            "m": list(ratios), "bulk": [b for b, _ in ratios.values()],
            "fracture": [f for _, f in ratios.values()]}


def isotropic_stretch() -> dict:
    """Mirrors test_isotropic_stretch_energy_matches_lattice_sum_and_9ks2_over_2: W at the
    centre against the lattice sum (both calibrations) and, lattice calibration, 9 k s^2 / 2."""
    off_sum, lattice_over_continuum = [], []
    for dimension in DIMENSIONS:
        for calibration in ("lattice", "continuum"):
            mat = thesis_material(2, dimension, calibration)
            w = isotropic_stretch_energy(mat, STRETCH)
            off_sum.append(abs(w / lattice_sum_energy(mat, STRETCH) - 1.0))
            if calibration == "lattice":
                lattice_over_continuum.append(w / continuum_energy(mat, STRETCH))
    return {"what": "isotropic stretch 1e-4, m = 2, 3D / plane stress / plane strain: largest "
                    "|W / lattice sum - 1| over both calibrations, and W / (9 k s^2 / 2) (its 2D "
                    "forms) with the lattice calibration",
            "dimensions": list(DIMENSIONS), "max_relative_off_lattice_sum": max(off_sum),
            "lattice_calibration_over_continuum": lattice_over_continuum}


def poisson_ratio() -> dict:
    """Mirrors test_uniaxial_stretch_gives_the_pmb_poisson_ratio (3D, m = 2 and 4): the lateral
    strain minimising W at a fixed axial stretch, the vertex of a parabola through three W."""
    nus, lattice = [], []
    for m in (2, 4):
        mat = thesis_material(m, "3d")
        h = 0.3 * STRETCH

        def w(el, mat=mat):
            strain = np.diag([STRETCH, el, el])
            return energy_density_of_strain(mat, strain)

        w0, wp, wm = w(0.0), w(h), w(-h)
        nus.append(h * (wp - wm) / (2.0 * (wp - 2.0 * w0 + wm)) / STRETCH)
        lattice.append(lattice_poisson_ratio(mat))
    return {"what": "Poisson ratio under uniaxial stress 1e-4 along a lattice axis, 3D, m = 2 "
                    "and 4 (the continuum PMB value 1/4), and the lattice sum's C12 / (C11 + C12)",
            "m": [2, 4], "poisson_ratio": nus, "lattice_sum": lattice, "continuum": 0.25}


#: the shear plates of the tests (dimension, m, free layers): the 5 % configurations of
#: test_shear_plate_reaches_tau_h_over_g_within_5_percent and the thesis's m = 2 of
#: test_shear_plate_at_m2_follows_the_lattice_shear_modulus
SHEAR_PLATES = (("3d", 3, 24), ("plane_stress", 4, 48), ("3d", 2, 12), ("plane_stress", 2, 12))


def shear_plates() -> dict:
    """The relaxed shear plate (cases.relax_shear_plate, the tests' tolerance 1e-9) with both
    calibrations: u_top / (tau h / G); the lattice's C44 / G; the linearised chain's u_top."""
    plates = []
    for dimension, m, layers in SHEAR_PLATES:
        plate = {"dimension": dimension, "m": m, "free_layers": layers}
        for calibration in ("lattice", "continuum"):
            mat = thesis_material(m, dimension, calibration)
            ref = TAU * layers * mat.spacing / mat.shear_modulus
            u_top, _ = relax_shear_plate(mat, TAU, layers, tolerance=1e-9)
            plate[calibration] = u_top / ref
            plate[f"{calibration}_chain"] = float(
                shear_chain_displacement(mat, TAU, layers)[-1] / ref)
        lattice = thesis_material(m, dimension)
        plate["c44_over_g"] = lattice_shear_modulus(lattice) / lattice.shear_modulus
        plate["bulk_ratio"] = lattice.lattice_ratios[0]
        plates.append(plate)
    return {"what": "shear plate, 2 anchored layers under free ones, traction 0.01 Pa on the "
                    "top: u_top / (tau h / G) relaxed (lattice and continuum calibration), the "
                    "linearised chain's, the lattice's C44 / G and the lattice-sum bulk ratio",
            "plates": plates}


def separation() -> dict:
    """test_separation_work_is_g0_times_area: cases.separation_work over G0 A, m = 2."""
    runs = []
    for dimension in DIMENSIONS:
        run = {"dimension": dimension}
        for calibration in ("lattice", "continuum"):
            mat = thesis_material(2, dimension, calibration)
            work, area, _ = separation_work(mat)
            run[calibration] = work / (mat.fracture_energy * area)
        run["fracture_ratio"] = thesis_material(2, dimension).lattice_ratios[1]
        runs.append(run)
    return {"what": "work to separate two halves of a block / (G0 A), m = 2, 4000 increments, "
                    "lattice and continuum calibration; the lattice-sum fracture ratio",
            "runs": runs}


def _periodic(shape, mat) -> Body:
    """test_peridynamics_dynamics.py's ``_periodic``."""
    return Body.box(shape, mat.spacing, periodic=(True, True, True))


def momentum_energy() -> dict:
    """Mirrors test_linear_momentum_is_conserved_to_round_off (both integrators) and
    test_total_energy_is_conserved_over_1000_steps_at_half_the_stable_step (Verlet)."""
    mat = thesis_material(2)
    momentum = {}
    for integrator in ("verlet", "rk3"):
        body = _periodic((6, 6, 6), mat)
        probe = Solid(body, mat, integrator=integrator)
        solid = Solid(body, mat, integrator=integrator, time_step=0.5 * probe.critical_time_step)
        rng = np.random.default_rng(1)
        v = 1e-3 * mat.wave_speed * rng.standard_normal((body.n_particles, 3))
        v += 0.1 * mat.wave_speed
        solid.set_state(velocity=v)
        p0 = solid.momentum()
        scale = (mat.density * solid.volume[:, None] * np.abs(v)).sum()
        for _ in range(1000):
            solid.step()
        momentum[integrator] = float(np.abs(solid.momentum() - p0).max() / scale)
    body = _periodic((96, 5, 5), mat)
    solid = Solid(body, mat, time_step=0.5 * Solid(body, mat).critical_time_step)
    length = 96 * mat.spacing
    u = np.zeros((body.n_particles, 3))
    u[:, 0] = 1e-4 * length / (2 * math.pi) * np.sin(
        2 * math.pi * solid.reference_positions[:, 0] / length)
    solid.set_state(displacement=u)
    e0, worst = solid.initial_energy, 0.0
    for _ in range(1000):
        solid.step()
        worst = max(worst, abs(solid.kinetic_energy() + solid.strain_energy - e0) / e0)
    return {"what": "1000 steps at half the stable step, m = 2: momentum change over the sum "
                    "of |momentum| (periodic 6^3 block, random velocities and a drift), and the "
                    "largest relative change of the total energy (Verlet, a 96 dx longitudinal "
                    "wave at strain 1e-4, no damping)",
            "momentum_change_over_scale": momentum, "energy_worst_relative": worst}


def restart() -> dict:
    """Mirrors test_restart_from_hdf5_reproduces_the_uninterrupted_run_exactly: 60 steps, save,
    60 more against the state read back; the fields compared for equality."""
    mat = thesis_material(2)
    body = Body.box((6, 6, 10), mat.spacing, periodic=(True, True, False), anchored_layers=2)
    same, broken = {}, {}
    for integrator in ("verlet", "rk3"):
        a = Solid(body, mat, integrator=integrator, damping=1000.0)
        loads = np.zeros((body.n_particles, 3))
        loads[body.layer(-1)] = (4.0 / mat.spacing, 0.0, -1.0 / mat.spacing)
        a.set_loads(loads)
        for _ in range(60):
            a.step()
        with tempfile.TemporaryDirectory() as tmp:
            save_state(a, Path(tmp) / "state.h5")
            a.advance(60 * a.time_step)
            b = load_state(Path(tmp) / "state.h5")
        b.advance(60 * b.time_step)
        fields = ("displacement", "velocity", "acceleration", "damage", "eroded")
        same[integrator] = (all(np.array_equal(getattr(a, f), getattr(b, f)) for f in fields)
                            and np.array_equal(a.bonds.bond, b.bonds.bond)
                            and (a.time, a.step_count) == (b.time, b.step_count))
        broken[integrator] = int(a.bonds_broken)
    return {"what": "restart from HDF5 after 60 of 120 steps (6 x 6 x 10 plate, a load that "
                    "breaks bonds): every field, bond state, time and step count equal to the "
                    "uninterrupted run's",
            "bit_for_bit": same, "bonds_broken": broken}


DX = 1.0e-3  # test_peridynamics_stencil.py's lattice spacing
#: test_peridynamics_stencil.py's ``_body`` lattices: (shape, periodic); "holes" drops 15 %
STENCIL_LATTICES = {"free": ((9, 8, 7), (False, False, False)),
                    "xy": ((9, 8, 7), (True, True, False)),
                    "xz": ((7, 6, 8), (True, False, True)),
                    "xyz": ((6, 7, 5), (True, True, True)),
                    "2d": ((12, 9), (True, False, False)), "holes": ((9, 8, 7), None)}


def _stencil_pass(case: str) -> dict:
    """Mirrors test_stencil_pass_equals_the_csr_pass (its ``_both_passes``): one CSR pass and
    one stencil pass on the same random state at 0.7 of the critical stretch."""
    shape, periodic = STENCIL_LATTICES[case]
    if periodic is None:
        mask = np.random.default_rng(3).random(shape) > 0.15
        body = Body.from_mask(mask, DX, periodic=(True, False, False))
    else:
        body = Body.box(shape, DX, periodic=periodic)
    dimension = "3d" if len(shape) == 3 else "plane_strain"
    mat = PMBMaterial(youngs_modulus=50.0, density=5000.0, fracture_energy=1.32e-3, spacing=DX,
                      horizon_ratio=2.0, dimension=dimension)
    bonds = build_bonds(body, mat)
    n, s0 = body.n_particles, mat.critical_stretch
    rng = np.random.default_rng(0)
    u = rng.normal(size=(n, 3)) * DX * s0 * 0.7
    v = rng.normal(size=(n, 3))
    if dimension != "3d":
        u[:, 2] = v[:, 2] = 0.0
    vol = mat.particle_volume * (1.0 + 0.1 * rng.random(n))
    cbeta = mat.micromodulus * bonds.beta
    stencil = StencilBonds(body, bonds, mat.horizon_ratio, DX, cbeta, vol)
    before = bonds.intact.copy()
    nchunk = len(bonds.chunk_start) - 1
    force, vsum = np.zeros((n, 3)), np.zeros((n, 3))
    energy, broken, released = np.zeros(nchunk), np.zeros(nchunk, np.int64), np.zeros(nchunk)
    K.bond_forces(u, vol, bonds.indptr, bonds.partner, bonds.bond, bonds.chunk_start,
                  bonds.bond_length, bonds.inverse_length, cbeta, DX, s0, force, energy,
                  broken, released, v, bonds.beta, vsum, True)
    csr_broken = np.flatnonzero(before & ~bonds.intact)
    st_force, st_vsum = np.zeros((n, 3)), np.zeros((n, 3))
    st_energy, _, st_new = stencil.bond_forces(u, v, s0, st_force, st_vsum, True)
    expect = np.zeros(n)
    K.intact_family_volume(vol, bonds.indptr, bonds.partner, bonds.bond, bonds.chunk_start,
                           bonds.beta, expect)
    got = np.full(n, -1.0)
    stencil.intact_volume(stencil.touched, got)
    t = stencil.touched
    return {"lattice": case, "bonds_broken": int(broken.sum()),
            "force_off_over_largest": float(np.abs(st_force - force).max() / np.abs(force).max()),
            "same_breaks": bool(st_new == broken.sum()
                                and np.array_equal(np.sort(stencil.broken_csr), csr_broken)),
            "energy_relative_off": float(abs(st_energy / energy.sum() - 1.0)),
            "intact_volume_relative_off": float(np.abs(got[t] / expect[t] - 1.0).max())}


def _stencil_bar() -> dict:
    """Mirrors test_a_stretched_solid_breaks_and_detaches_the_same_with_either_kernel: a bar
    pulled apart, 400 steps with each bond pass."""
    runs = {}
    for kernel in ("stencil", "csr"):
        mat = PMBMaterial(youngs_modulus=50.0, density=5000.0, fracture_energy=1.32e-3,
                          spacing=DX, horizon_ratio=2.0)
        body = Body.box((14, 5, 5), DX, periodic=(False, True, True))
        body.anchored[body.lattice_index[:, 0] < 2] = True
        solid = Solid(body, mat, damping=1000.0, bond_kernel=kernel)
        loads = np.zeros((body.n_particles, 3))
        loads[body.lattice_index[:, 0] >= 12, 0] = (40.0 * mat.youngs_modulus
                                                     * mat.critical_stretch / DX)
        solid.set_loads(loads)
        for _ in range(400):
            solid.step()
        runs[kernel] = solid
    a, b = runs["stencil"], runs["csr"]
    return {"bonds_broken": int(b.bonds_broken),
            "same_breaks": bool(a.bonds_broken == b.bonds_broken
                                and np.array_equal(a.bonds.bond, b.bonds.bond)),
            "same_eroded": bool(np.array_equal(a.eroded, b.eroded)),
            "displacement_off_over_largest": float(np.abs(a.displacement - b.displacement).max()
                                                   / np.abs(b.displacement).max()),
            "damage_off": float(np.abs(a.damage - b.damage).max())}


def stencil_csr() -> dict:
    """The stencil bond pass against the CSR pass (test_peridynamics_stencil.py)."""
    passes = [_stencil_pass(case) for case in STENCIL_LATTICES]
    return {"what": "one bond pass each on six lattices (free, periodic x-y, x-z, x-y-z, 2D, "
                    "holes) at 0.7 s0: forces' largest difference over the largest force, the "
                    "same bonds broken, energy and intact family volume; and a bar pulled apart "
                    "over 400 steps with each pass",
            "passes": passes, "bar": _stencil_bar()}


def split_wave() -> dict:
    """Mirrors test_a_long_wave_of_relative_motion_decays_at_its_exact_rate_at_any_step: the
    16-spacing wave at c h / rho_s = 5 a step (10 steps, and 20 of half the step for the
    order), the 80-spacing wave at Phic = 1000 and the 10.8 ms step (10 steps)."""
    waves = []
    for length, c, dt, steps in ((16, 2.5e6, 0.01, 10), (80, DAMPING_PHIC_1000, 0.0108, 10)):
        factor, exact = relative_motion_decay(c, dt, steps, length)
        wave = {"spacings": length, "damping": c, "time_step_s": dt, "steps": steps,
                "c_h_over_rho": c * dt / THESIS['density'], "factor": factor, "exact": exact,
                "relative_off": abs(factor / exact - 1.0)}
        if length == 16:
            fine, _ = relative_motion_decay(c, dt / 2, 2 * steps, length)
            wave["half_step_factor"] = fine
            wave["order"] = math.log2(abs(factor - exact) / abs(fine - exact))
        waves.append(wave)
    return {"what": "a wave of relative motion damped alone (split, E = 1e-6 Pa: the bonds' "
                    "force out of it) on a periodic block: its decay factor against the exact "
                    "exp(-c lambda t / rho_s), and the order from halving the step",
            "waves": waves}


def split_thesis_damping() -> dict:
    """Mirrors test_the_thesis_damping_number_runs_at_the_undamped_step_and_keeps_the_static_shear:
    Phic = 1000 split at its default step (0.9 x the undamped bound), the explicit damping at
    that step, and 1 Pa of shear for 12 s against dynamic relaxation (c_b = 5e4)."""
    explicit = damping_plate(DAMPING_PHIC_1000, "explicit")
    split = damping_plate(DAMPING_PHIC_1000, "split")
    undamped = damping_plate(0.0, "explicit").critical_time_step
    fast = damping_plate(DAMPING_PHIC_1000, "explicit", dt=split.time_step)
    fast.set_state(velocity=vibrating(fast))
    try:
        fast.advance(40 * split.time_step)
        explicit_stopped = False
    except InstabilityError:
        explicit_stopped = True
    top = np.isclose(split.reference_positions[:, 2], split.reference_positions[:, 2].max())
    loads = np.zeros((split.n_particles, 3))
    loads[top, 0] = 1.0 / THESIS['spacing']  # 1 Pa of shear on the top layer
    relaxed = damping_plate(0.0, "explicit", cb=5e4)
    for s in (split, relaxed):
        s.set_loads(loads)
        s.advance(12.0)
    static = relaxed.displacement[top, 0].mean()
    expected = split.initial_energy + split.external_work + split.damping_work
    return {"what": "Phic = 1000 split at 0.9 x the undamped bound on the 6 x 6 x 14 plate: the "
                    "step over the explicit damped bound, whether the explicit damping at that "
                    "step is stopped (40 steps), 1 Pa of shear for 12 s: the top's mean "
                    "deflection against dynamic relaxation's (c_b = 5e4), the kinetic energy and "
                    "the energy balance's miss over the loads' work",
            "time_step_over_undamped_bound": split.time_step / undamped,
            "time_step_over_explicit_bound": split.time_step / explicit.critical_time_step,
            "explicit_stopped_at_that_step": explicit_stopped, "duration_s": 12.0,
            "static_relative_off": float(abs(split.displacement[top, 0].mean() / static - 1.0)),
            "kinetic_over_work": float(split.kinetic_energy() / split.external_work),
            "balance_off_over_work": float(abs(split.kinetic_energy() + split.strain_energy
                                               - expected) / split.external_work)}


#: the checks in the table's order: name -> (function, its one printed line from its result)
CHECKS: dict[str, tuple[Callable[[], dict], Callable[[dict], str]]] = {
    "lattice_ratios": (lattice_ratios, lambda r: "bulk " + ", ".join(
        f"{x:.4f}" for x in r["bulk"]) + "; fracture " + ", ".join(
        f"{x:.4f}" for x in r["fracture"])),
    "isotropic_stretch": (isotropic_stretch, lambda r: (
        f"off the lattice sum {r['max_relative_off_lattice_sum']:.1e}; over 9ks^2/2 "
        + ", ".join(f"{x:.4f}" for x in r["lattice_calibration_over_continuum"]))),
    "poisson_ratio": (poisson_ratio, lambda r: " / ".join(
        f"{x:.4f}" for x in r["poisson_ratio"])),
    "shear_plates": (shear_plates, lambda r: "; ".join(
        f"{p['dimension']} m={p['m']} {p['free_layers']}: {p['lattice']:.4f} / "
        f"{p['continuum']:.4f}" for p in r["plates"])),
    "separation_work": (separation, lambda r: "; ".join(
        f"{p['dimension']}: {p['lattice']:.4f} / {p['continuum']:.4f}" for p in r["runs"])),
    "momentum_energy": (momentum_energy, lambda r: (
        "momentum " + ", ".join(f"{k} {v:.1e}" for k, v in
                                r["momentum_change_over_scale"].items())
        + f"; energy {r['energy_worst_relative']:.1e}")),
    "restart": (restart, lambda r: ", ".join(f"{k} {'bit-for-bit' if v else 'DIFFERS'}"
                                             for k, v in r["bit_for_bit"].items())),
    "stencil_csr": (stencil_csr, lambda r: (
        f"forces off {max(p['force_off_over_largest'] for p in r['passes']):.1e}, breaks "
        f"{'same' if all(p['same_breaks'] for p in r['passes']) else 'DIFFER'}; bar damage off "
        f"{r['bar']['damage_off']:.1e}")),
    "split_wave": (split_wave, lambda r: "; ".join(
        f"{w['spacings']} spacings: {w['factor']:.4f} against {w['exact']:.4f}"
        + (f", order {w['order']:.2f}" if "order" in w else "") for w in r["waves"])),
    "split_thesis_damping": (split_thesis_damping, lambda r: (
        f"{r['time_step_over_explicit_bound']:.1f}x the explicit bound, explicit "
        f"{'stopped' if r['explicit_stopped_at_that_step'] else 'NOT STOPPED'}; static off "
        f"{r['static_relative_off']:.1e}, balance off {r['balance_off_over_work']:.1e}")),
}


def main() -> int:
    checks = measure_each(CHECKS)
    write_record(OUT, {"what": "the peridynamics checks of the tests (tests/peridynamics/), "
                               "measured", "command": COMMAND,
                       "machine": machine(numba_threads=numba.get_num_threads()),
                       "checks": checks})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
