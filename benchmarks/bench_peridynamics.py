"""Benchmark of the peridynamics solver on the thesis plate (288 x 144 x 14, m = 2, periodic x y).

Measures: neighbour build time, bytes per bond, bond updates per second of the bond-force
kernel (each intact bond counted once per evaluation) and of a full velocity-Verlet step with
the thesis damping, against a straightforward numpy implementation measured in the same run;
and the two bond passes side by side (``bond_kernels``: the CSR pass and the stencil pass,
``Solid(bond_kernel=...)``), in alternating rounds on 1 and 2 threads: seconds per pass
(median over the rounds), ns per bond, the stencil's speed-up within each round (median), and
a damped Verlet step with each.

    .venv/bin/python benchmarks/bench_peridynamics.py [--shape 288 144 14] [--repeats 10]
        [--rounds 5]
    .venv/bin/python benchmarks/bench_peridynamics.py --stability

Writes benchmarks/results/peridynamics.json; with --stability, the measured stability limits
(bisection, as in the tests) to benchmarks/results/peridynamics_stability.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

from peridynamics import kernels as K
from peridynamics.body import Body
from peridynamics.cases import THESIS, measure_stability_limit, thesis_material
from peridynamics.neighbours import build_bonds
from peridynamics.solid import BOND_KERNELS, Solid
from peridynamics.stability import lattice_max_frequency, silling_askari_time_step


def numpy_bond_forces(u, vol, i, j, off, n2, intact, inv_len, cb, dx, s0):
    """Reference: the same force density with whole-array numpy operations (bincount scatter)."""
    y = dx * off + (u[j] - u[i])
    ly = np.sqrt((y * y).sum(axis=1))
    s = ly * inv_len[n2] - 1.0
    intact &= ~(s > s0)
    g = np.where(intact, cb[n2] * s / ly, 0.0)
    n = len(u)
    force = np.empty_like(u)
    for d in range(3):
        fd = g * y[:, d]
        force[:, d] = np.bincount(i, weights=fd * vol[j], minlength=n) - np.bincount(
            j, weights=fd * vol[i], minlength=n
        )
    return force


def numpy_reference(bonds, u, vol, cb, mat, force):
    """Time the numpy reference on the same bonds; return (seconds, max relative difference)."""
    i = bonds.owner()
    j = bonds.partner.astype(np.int64)
    off = bonds.bond[:, :3].astype(np.float64)
    n2 = (bonds.bond[:, :3].astype(np.int64) ** 2).sum(axis=1)
    intact = bonds.intact.copy()

    def run():
        return numpy_bond_forces(
            u,
            vol,
            i,
            j,
            off,
            n2,
            intact,
            bonds.inverse_length,
            cb,
            mat.spacing,
            mat.critical_stretch,
        )

    f_ref = run()
    t, _ = best_of(run, 2)
    return t, float(np.abs(f_ref - force).max() / np.abs(f_ref).max())


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), float(np.median(times))


def kernel_comparison(body, mat, repeats: int, rounds: int) -> dict:
    """The CSR and the stencil bond pass, and a Verlet step with each, in alternating rounds."""
    solids = {k: Solid(body, mat, damping=THESIS["damping"], bond_kernel=k) for k in BOND_KERNELS}
    rng = np.random.default_rng(1)
    u = 1e-3 * mat.critical_stretch * mat.spacing * rng.standard_normal((body.n_particles, 3))
    loads = np.zeros((body.n_particles, 3))
    loads[body.layer(-1), 0] = 0.5 / mat.spacing
    for s in solids.values():
        s.displacement[:] = u
        s.set_loads(loads)
        s.step()
    out: dict = {"bonds": solids["csr"].bonds.n_bonds, "rounds": rounds, "repeats": repeats}
    before = numba.get_num_threads()
    for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        numba.set_num_threads(threads)
        times: dict = {f"{k}_{what}": [] for k in BOND_KERNELS for what in ("pass", "step")}
        for r in range(rounds):
            order = BOND_KERNELS if r % 2 == 0 else BOND_KERNELS[::-1]
            for k in order:
                s = solids[k]
                s.threads = threads
                times[f"{k}_pass"].append(best_of(s.compute_bond_forces, repeats)[0])
                times[f"{k}_step"].append(best_of(s.step, repeats)[0])
        row = {key: float(np.median(v)) for key, v in times.items()}
        row["csr_ns_per_bond"] = row["csr_pass"] / out["bonds"] * 1e9
        row["stencil_ns_per_bond"] = row["stencil_pass"] / out["bonds"] * 1e9
        for what in ("pass", "step"):
            row[f"stencil_speedup_{what}"] = float(np.median(
                np.array(times[f"csr_{what}"]) / np.array(times[f"stencil_{what}"])))
        out[f"threads_{threads}"] = row
        print(f"threads {threads}: " + ", ".join(f"{k} {v:.4g}" for k, v in row.items()),
              flush=True)
    numba.set_num_threads(before)
    return out


def stability(output: Path) -> None:
    """Measured stability limits against the computed bound and the thesis's dt_max."""
    rows = []
    for integrator in ("verlet", "rk3"):
        for m in (2, 3):
            mat = thesis_material(m)
            limit, crit = measure_stability_limit(mat, integrator, steps=1000, iterations=10)
            th = mat.thesis_time_step()
            rows.append(
                {
                    "integrator": integrator,
                    "m": m,
                    "measured_limit_s": limit,
                    "computed_critical_s": crit,
                    "measured_over_computed": limit / crit,
                    "thesis_dt_max_s": th,
                    "measured_over_thesis": limit / th,
                    "silling_askari_over_thesis": silling_askari_time_step(mat) / th,
                    "omega_max_rad_s": lattice_max_frequency(mat),
                }
            )
            print(rows[-1])
    output.write_text(
        json.dumps(
            {
                "case": "periodic 8^3 block, lattice calibration, thesis "
                "material; unstable = energy x100 within 1000 steps",
                "command": "python benchmarks/bench_peridynamics.py --stability",
                "results": rows,
            },
            indent=2,
        )
        + "\n"
    )


def kernel_timing(bonds, mat, n: int, repeats: int) -> tuple[float, float, float, float]:
    """The bond-force kernel on random small displacements: (best and median seconds per
    pass, the numpy reference's seconds, their largest relative difference)."""
    rng = np.random.default_rng(0)
    u = 1e-3 * mat.critical_stretch * mat.spacing * rng.standard_normal((n, 3))
    vol = np.full(n, mat.particle_volume)
    force = np.zeros((n, 3))
    nchunk = len(bonds.chunk_start) - 1
    e, nbk, rel = np.zeros(nchunk), np.zeros(nchunk, np.int64), np.zeros(nchunk)
    cb = mat.micromodulus * bonds.beta

    def kernel():
        K.bond_forces(
            u,
            vol,
            bonds.indptr,
            bonds.partner,
            bonds.bond,
            bonds.chunk_start,
            bonds.bond_length,
            bonds.inverse_length,
            cb,
            mat.spacing,
            mat.critical_stretch,
            force,
            e,
            nbk,
            rel,
            force,
            bonds.beta,
            force,
            False,
        )

    kernel()
    t_kernel, t_kernel_med = best_of(kernel, repeats)

    t_numpy, agreement = numpy_reference(bonds, u, vol, cb, mat, force)
    return t_kernel, t_kernel_med, t_numpy, agreement


def step_timing(body, mat, repeats: int) -> dict:
    """A whole Verlet step of the solid with the thesis's damping and without: seconds per
    step (best, median), the set-up's seconds and the critical step."""
    n = body.n_particles
    t0 = time.perf_counter()
    solid = Solid(body, mat, damping=THESIS["damping"])
    t_setup = time.perf_counter() - t0
    loads = np.zeros((n, 3))
    loads[body.layer(-1), 0] = 0.5 / mat.spacing
    solid.set_loads(loads)
    solid.step()
    t_step, t_step_med = best_of(solid.step, repeats)
    solid_nodamp = Solid(body, mat)
    solid_nodamp.step()
    t_step_nd, _ = best_of(solid_nodamp.step, repeats)
    return {"setup": t_setup, "step": t_step, "step_median": t_step_med,
            "step_no_damping": t_step_nd, "critical_time_step": solid.critical_time_step}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shape", type=int, nargs=3, default=[288, 144, 14])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=5,
                        help="alternating rounds of the CSR/stencil comparison")
    parser.add_argument(
        "--stability", action="store_true", help="measure the stability limits instead"
    )
    parser.add_argument(
        "--output", default=str(Path(__file__).parent / "results" / "peridynamics.json")
    )
    args = parser.parse_args()
    if args.stability:
        stability(Path(__file__).parent / "results" / "peridynamics_stability.json")
        return
    mat = thesis_material(2)
    body = Body.box(args.shape, mat.spacing, periodic=(True, True, False), anchored_layers=2)
    n = body.n_particles

    build_bonds(Body.box((8, 8, 8), mat.spacing), mat)  # compile outside the timing
    t_build, _ = best_of(lambda: build_bonds(body, mat), 3)
    bonds = build_bonds(body, mat)
    nbond = bonds.n_bonds

    kernel_time, kernel_median, numpy_time, agreement = kernel_timing(bonds, mat, n,
                                                                      args.repeats)
    comparison = kernel_comparison(body, mat, max(2, args.repeats // 2), args.rounds)
    steps = step_timing(body, mat, args.repeats)

    result = {
        "case": f"thesis plate {args.shape[0]} x {args.shape[1]} x {args.shape[2]}, m = 2, "
        "periodic x y, 2 anchored layers, lattice calibration",
        "command": "python benchmarks/bench_peridynamics.py " + " ".join(
            f"--{k} {' '.join(map(str, v)) if isinstance(v, list) else v}"
            for k, v in (("shape", args.shape), ("repeats", args.repeats),
                         ("rounds", args.rounds))),
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "load_average_at_end": os.getloadavg(),
        },
        "particles": n,
        "bonds": nbond,
        "bytes_per_bond": bonds.bytes_per_bond,
        "neighbour_build_s": t_build,
        "bond_force_kernel_s": kernel_time,
        "bond_force_kernel_median_s": kernel_median,
        "bond_updates_per_s": nbond / kernel_time,
        "numpy_reference_s": numpy_time,
        "numpy_bond_updates_per_s": nbond / numpy_time,
        "speedup_over_numpy": numpy_time / kernel_time,
        "numpy_agreement_max_rel": agreement,
        "solid_setup_s": steps["setup"],
        "verlet_step_s": steps["step"],
        "verlet_step_median_s": steps["step_median"],
        "verlet_step_bond_updates_per_s": nbond / steps["step"],
        "verlet_step_no_damping_s": steps["step_no_damping"],
        "critical_time_step_s": steps["critical_time_step"],
        "thesis_time_step_s": mat.thesis_time_step(),
        "bond_kernels": comparison,
    }
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
