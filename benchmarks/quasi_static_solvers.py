"""Solvers for a quasi-static plate, measured on the reduced erosion scene's plate.

The equilibrium of the PMB lattice under a window's loads, linearised about the reference
(small strains: a soil's plate under the flow's ~1 Pa deforms by ~1e-6 of its thickness),
is K u = V b over the free particles: K_ij = -c0 beta V_i V_j e e^T / |xi| per bond
(e = xi / |xi|), K_ii = -sum_j K_ij, b the load density. This script assembles K for the
plate of ``channel_erosion_reduced.toml`` (120 x 60 x 14 particles, 12 free layers, 3.75 M
bonds; 259 200 unknowns) with scipy.sparse and solves it to a residual of 1e-6 of the load
with

- conjugate gradients (scipy) preconditioned by the diagonal (Jacobi);
- conjugate gradients preconditioned by smoothed-aggregation multigrid (pyamg), its set-up
  apart;
- conjugate gradients preconditioned by the intact lattice's exact inverse through the Fourier
  transform along the plate's periodic axes (``peridynamics.quasi_static.LatticeInverse``, the
  quasi-static solver's), its set-up apart;

each from zero, then warm from the last solution for the next window's loads: the same field
1 % changed, and a new field of fluctuations (the turbulent loads decorrelate in a few
windows). The loads: 1 Pa of shear on the top layer with 30 % fluctuations, and 0.3 Pa of
normal fluctuations, seeded. Besides: one stencil bond pass (the product a matrix-free
solver would use in place of the assembled one) and one assembled product, timed.

Per solver: iterations, wall time, the residual reached. Then whole windows of the solver as
the plate runs it (``Solid(dynamics='quasi-static').advance``: the equilibrium of the full PMB
force, the breaking pass, the detachment), four windows of fresh loads. Writes
``benchmarks/results/quasi_static_solvers.json``.

    python benchmarks/quasi_static_solvers.py [--tolerance 1e-6]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pyamg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coupler.coupling.plate import plate_from_scene
from coupler.coupling.solid_process import build_solid
from coupler.scene import load_scene
from peridynamics.quasi_static import LatticeInverse
from peridynamics.solid import Solid

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "channel_erosion_reduced.toml"
OUT = ROOT / "benchmarks" / "results" / "quasi_static_solvers.json"


def linear_stiffness(solid) -> sp.csr_matrix:
    """K (3N x 3N, CSR) of the intact lattice linearised about the reference, V_i times the
    force density's Jacobian (symmetric)."""
    b, dx = solid.bonds, solid.material.spacing
    i, j = b.owner(), b.partner.astype(np.int64)
    n2 = (b.bond[:, :3].astype(np.int64) ** 2).sum(axis=1)
    inv_len = b.inverse_length[n2]
    e = b.bond[:, :3] * dx * inv_len[:, None]
    k = solid._cbeta[n2] * inv_len * solid.volume[i] * solid.volume[j]
    rows, cols, vals = [], [], []
    for a in range(3):
        for c in range(3):
            v = k * e[:, a] * e[:, c]
            rows += [3 * i + a, 3 * j + a, 3 * i + a, 3 * j + a]
            cols += [3 * j + c, 3 * i + c, 3 * i + c, 3 * j + c]
            vals += [-v, -v, v, v]
    n = 3 * solid.n_particles
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def loads(solid, rng, fluctuation: float = 0.3) -> np.ndarray:
    """Load density [N/m^3] on the top layer: 1 Pa of shear, fluctuating, and normal noise."""
    z = solid.reference_positions[:, 2]
    top = np.isclose(z, z.max())
    dx = solid.material.spacing
    b = np.zeros((solid.n_particles, 3))
    b[top, 0] = (1.0 + fluctuation * rng.standard_normal(top.sum())) / dx
    b[top, 2] = fluctuation * rng.standard_normal(top.sum()) / dx
    return b


def timed(f):
    t0 = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args()
    tol = args.tolerance
    solid = build_solid(plate_from_scene(load_scene(SCENE)), load_scene(SCENE)["solid"])
    full, assembly_s = timed(lambda: linear_stiffness(solid))
    free = np.repeat(solid.free, 3)
    K = full[free][:, free].tocsr()
    print(f"[qs] K: {K.shape[0]} unknowns, {K.nnz} non-zeros, assembled in {assembly_s:.1f} s",
          flush=True)
    rng = np.random.default_rng(0)
    first = (loads(solid, rng) * solid.volume[:, None]).reshape(-1)[free]
    changed = first * (1.0 + 0.01 * rng.standard_normal(first.shape))
    fresh = (loads(solid, rng) * solid.volume[:, None]).reshape(-1)[free]
    cases = (("from zero", first), ("warm, load 1 % changed", changed),
             ("warm, new fluctuations", fresh))

    def residual(x, f):
        return float(np.linalg.norm(K @ x - f) / np.linalg.norm(f))

    record = {"command": "python benchmarks/quasi_static_solvers.py", "scene": SCENE.name,
              "unknowns": int(K.shape[0]), "nonzeros": int(K.nnz), "tolerance": tol,
              "assembly_s": assembly_s, "solvers": {}}
    _, record["assembled_product_s"] = timed(lambda: K @ first)
    solid.displacement[:] = 1e-9
    _, record["stencil_pass_s"] = timed(lambda: solid._stencil.bond_forces(
        solid.displacement, solid.velocity, np.inf, solid.force, solid._vsum, False))
    _, record["stencil_pass_s"] = timed(lambda: solid._stencil.bond_forces(
        solid.displacement, solid.velocity, np.inf, solid.force, solid._vsum, False))

    def cg_with(preconditioner):
        def solve(f, x0):
            count = [0]
            x, info = spla.cg(K, f, x0=x0, rtol=tol, M=preconditioner, maxiter=10_000,
                              callback=lambda _: count.__setitem__(0, count[0] + 1))
            if info != 0:
                raise RuntimeError(f"CG did not reach {tol:g} in {count[0]} iterations")
            return x, count[0]
        return solve

    cg = cg_with(sp.diags(1.0 / K.diagonal()))  # Jacobi

    near_null = np.zeros((K.shape[0], 3))
    for a in range(3):
        near_null[a::3, a] = 1.0  # the translations
    ml, setup_s = timed(lambda: pyamg.smoothed_aggregation_solver(K, B=near_null,
                                                                  max_coarse=2000))

    def amg(f, x0):
        history: list[float] = []
        x = ml.solve(f, x0=x0, tol=tol, accel="cg", residuals=history, maxiter=500)
        return x, len(history) - 1

    lattice, lattice_setup_s = timed(lambda: LatticeInverse.of(solid))
    particles = np.flatnonzero(solid.free)
    fourier = spla.LinearOperator(K.shape, dtype=np.float64, matvec=lambda x: lattice.apply(
        x.reshape(-1, 3), particles).ravel())

    cg_fourier = cg_with(fourier)

    for name, solve, extra in (("CG, Jacobi", cg, {}),
                               ("CG, smoothed-aggregation AMG (pyamg)", amg,
                                {"setup_s": setup_s, "levels": len(ml.levels),
                                 "operator_complexity": float(ml.operator_complexity())}),
                               ("CG, the intact lattice's Fourier inverse", cg_fourier,
                                {"setup_s": lattice_setup_s})):
        runs, x = [], np.zeros(K.shape[0])
        for label, f in cases:
            (x, its), seconds = timed(lambda f=f, x=x, solve=solve: solve(f, x))
            runs.append({"case": label, "iterations": its, "wall_s": seconds,
                         "residual": residual(x, f)})
            print(f"[qs] {name}, {label}: {its} iterations, {seconds:.2f} s, residual "
                  f"{runs[-1]['residual']:.2e}", flush=True)
        record["solvers"][name] = {**extra, "runs": runs}
    plate = plate_from_scene(load_scene(SCENE))
    quasi, build_s = timed(lambda: Solid(plate.body, plate.material, dynamics="quasi-static"))
    windows = []
    for k in range(4):
        quasi.set_loads(loads(quasi, rng))
        _, seconds = timed(lambda: quasi.advance(0.01))
        q = quasi.quasi_static
        windows.append({"wall_s": seconds, "cg_iterations": q.last_iterations,
                        "rounds": q.last_rounds, "residual": q.last_residual,
                        "bonds_broken": quasi.bonds_broken})
        print(f"[qs] quasi-static window {k}: {seconds:.2f} s, {q.last_iterations} CG "
              f"iterations, residual {q.last_residual:.2e}", flush=True)
    record["quasi_static_windows"] = {"build_s": build_s, "windows": windows}
    OUT.write_text(json.dumps(record, indent=1) + "\n")
    print(f"[qs] -> {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
