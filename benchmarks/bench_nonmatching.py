"""The reduced erosion box with the thesis's solid lattice under the 45-cell fluid.

``workflows/scenes/channel_erosion_reduced.toml`` has the fluid's lattice for its solid (5 + 2
layers of 0.025 L0). Here the plate gets the thesis's lattice, ``[plate] solid_layers = 12``
(12 + 2 layers of 1.04e-2 L0, 2.4 particles per fluid cell), and the thesis's fracture energy
G0 = 1.32e-3 J/m^2 (the scene's 3.17e-3 only made up for its coarse lattice). Its box must be a
whole number of solid spacings along x and y: 1.2 x 0.6 L0 (115.2 x 57.6 spacings) becomes the
nearest 1.25 x 0.625 L0, 50 x 25 x 45 cells (120 x 60 x 14 particles), started from the shipped
turbulent state resampled onto it. A short spin-up, then coupled windows, once per window
length; per window the wall time of the fluid, the solid, the exchange and the coupler (the
history's ``timing``), and the mapping's own cost measured apart. Writes ``benchmarks/results/nonmatching.json``; the run folder
stays under ``runs/``.

With ``--bond-kernels stencil,csr`` each window length runs once per bond pass of the solid
(``[solid] bond_kernel``); ``solid_speedup_of_stencil`` is the CSR run's solid seconds per
coupled window over the stencil run's.

    nohup python benchmarks/bench_nonmatching.py [--coupled 300] [--spinup 50]
        [--window-steps 2,1] [--np 2] [--bond-kernels stencil] [--work runs/bench_nonmatching]
        > log 2>&1 &
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np

from coupler.coupling import CoupledRun
from coupler.coupling.history import TIMING
from coupler.coupling.plate import plate_from_scene
from coupler.foam.case import resample_state, write_case
from coupler.scene import scene_from_dict
from peridynamics.neighbours import build_bonds

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "channel_erosion_reduced.toml"
STATE = ROOT / "workflows" / "states" / "channel_re4500_reduced.npz"
OUT = ROOT / "benchmarks" / "results" / "nonmatching.json"
BOX = {"lx": 1.25, "nx": 50, "ly": 0.625, "ny": 25}  # whole in cells and in solid spacings
THESIS = {"solid_layers": 12, "fracture_energy": 1.32e-3}


def scene_raw(work: Path, spinup: int, window_steps: int, ranks: int,
              bond_kernel: str = "stencil") -> dict:
    """The reduced scene with the thesis's lattice, its box and its resampled initial state."""
    raw = tomllib.loads(SCENE.read_text())
    raw["solid"]["bond_kernel"] = bond_kernel
    raw["scene"]["name"] = "channel-erosion-reduced-thesis-lattice"
    raw["domain"].update(BOX)
    raw["plate"]["solid_layers"] = THESIS["solid_layers"]
    raw["solid"]["fracture_energy"] = THESIS["fracture_energy"]
    raw["coupling"].update(spinup_windows=spinup, window_steps=window_steps,
                           checkpoint_every=100)
    raw["parallel"]["ranks"] = ranks
    d = raw["domain"]
    state = work / "initial_state.npz"
    height = raw["plate"]["height"]
    resample_state(STATE, state, d["nx"], d["ny"], d["nz"] - round(height * d["nx"] / d["lx"]),
                   d["lx"], d["ly"], d["lz"] - height)
    raw["flow"]["initial_state"] = str(state)
    return raw


def mapping_cost(raw: dict, repeats: int = 20) -> dict:
    """Wall time [s] of one window's markers and loads through the mapping, in this process."""
    plate = plate_from_scene(scene_from_dict(raw))
    ref = plate.body.reference_positions
    eroded = np.zeros(plate.body.n_particles, bool)
    rng = np.random.default_rng(1)
    eroded[rng.choice(plate.free, 200, replace=False)] = True  # the weights rebuilt each time
    t0 = time.perf_counter()
    for k in range(repeats):
        eroded[plate.free[k]] = True
        markers = plate.markers(ref, ref, eroded, 2, 0.0, 1)
        plate.loads(rng.normal(size=(plate.n_markers, 3)), markers, True)
    per_window = (time.perf_counter() - t0) / repeats
    t0 = time.perf_counter()
    for _ in range(repeats):  # the weights kept (no particle eroded in the window)
        markers = plate.markers(ref, ref, eroded, 2, 0.0, 1)
        plate.loads(rng.normal(size=(plate.n_markers, 3)), markers, True)
    kept = (time.perf_counter() - t0) / repeats
    bonds = build_bonds(plate.body, plate.material)
    return {"particles": int(plate.body.n_particles), "markers": int(plate.n_markers),
            "bonds": int(bonds.n_bonds), "weights": int(plate.mapping.weights.nnz),
            "lattice": plate.lattice.describe(),
            "mapping_s_per_window_after_erosion": per_window,
            "mapping_s_per_window": kept}


def summarise(case: Path, spinup: int) -> dict:
    """Per-window costs and the run's course from its history."""
    with h5py.File(case / "history.h5") as h:
        timing = h["windows/timing"][:]
        coupled = h["windows/coupled"][:].astype(bool)
        eroded = h["windows/eroded"][:]
        bonds = h["windows/bonds_broken"][:]
        residual = h["windows/residual"][:]
        time_t0 = h["windows/time"][:]
        force = h["windows/force_n"][:]
        solid_load = h["windows/solid_load_n"][:]
    parts = {name: timing[:, getattr(TIMING, name)] for name in TIMING._fields}

    def mean(mask: np.ndarray) -> dict:
        m = {k: float(v[mask].mean()) if mask.any() else None for k, v in parts.items()}
        if mask.any():
            m["solid_exchange_coupler_over_fluid"] = \
                (m["solid"] + m["exchange"] + m["coupler"]) / m["fluid"]
        return m

    scale = float(np.abs(force).max())
    return {
        "windows": len(timing), "coupled_windows": int(coupled.sum()),
        "fluid_time_T0": [float(time_t0[0]), float(time_t0[-1])],
        "timing_s_per_window": {"spinup": mean(~coupled), "coupled": mean(coupled)},
        "eroded_at_end": int(eroded[-1]), "bonds_broken_at_end": int(bonds[-1]),
        "residual_median_coupled": float(np.median(residual[coupled])) if coupled.any()
        else None,
        "action_reaction_max_relative": float(
            np.abs(solid_load[:, :2] - force[:, :2]).max() / scale),
    }


def run_once(args: argparse.Namespace, window_steps: int, bond_kernel: str) -> dict:
    """One coupled run at ``window_steps``; its costs and course (an instability is a result)."""
    work = args.work / f"window_steps_{window_steps}_{bond_kernel}"
    work.mkdir(parents=True, exist_ok=True)
    case = work / "case"
    if case.exists():  # an earlier run's times and history would be continued, not redone
        shutil.rmtree(case)
    raw = scene_raw(work, args.spinup, window_steps, args.np, bond_kernel)
    write_case(scene_from_dict(raw), case, nranks=args.np)
    t0 = time.perf_counter()
    ended, error = None, None
    try:
        ended = CoupledRun(case, nranks=args.np).run(
            max_windows=args.spinup + args.coupled).ended_by
    except (RuntimeError, OSError, ValueError) as exc:  # an instability is a result here
        error = f"{type(exc).__name__}: {exc}"
    return {"window_steps": window_steps, "bond_kernel": bond_kernel,
            "wall_s": time.perf_counter() - t0,
            "ended_by": ended, "error": error,
            **(summarise(case, args.spinup) if (case / "history.h5").exists() else {})}


def speedups(runs: list[dict]) -> dict:
    """Per window length: the CSR pass's solid seconds per coupled window over the stencil's
    (both runs follow the same course to round-off)."""
    out = {}
    for w in sorted({r["window_steps"] for r in runs}):
        solid = {r["bond_kernel"]: r.get("timing_s_per_window", {}).get("coupled", {}).get("solid")
                 for r in runs if r["window_steps"] == w}
        if solid.get("csr") and solid.get("stencil"):
            out[f"window_steps_{w}"] = solid["csr"] / solid["stencil"]
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coupled", type=int, default=300, help="coupled windows")
    parser.add_argument("--spinup", type=int, default=50, help="spin-up windows")
    parser.add_argument("--window-steps", default="2,1",
                        help="fluid steps per window, one run each (comma-separated)")
    parser.add_argument("--np", type=int, default=2, help="fluid ranks")
    parser.add_argument("--bond-kernels", default="stencil",
                        help="the solid's bond passes, one run each per window length "
                             "(comma-separated: stencil, csr)")
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "bench_nonmatching")
    parser.add_argument("--output", type=Path, default=OUT)
    args = parser.parse_args()
    steps = [int(w) for w in args.window_steps.split(",")]
    kernels = [k.strip() for k in args.bond_kernels.split(",")]
    args.work.mkdir(parents=True, exist_ok=True)
    cost = mapping_cost(scene_raw(args.work, args.spinup, steps[0], args.np))
    print(f"[bench] {cost['lattice']}: {cost['particles']} particles, {cost['bonds']} bonds, "
          f"{cost['markers']} markers; mapping {cost['mapping_s_per_window'] * 1e3:.2f} ms per "
          f"window", flush=True)
    result = {
        "what": "reduced erosion box with the thesis's solid lattice under the 45-cell fluid",
        "command": f"python benchmarks/bench_nonmatching.py --coupled {args.coupled} "
                   f"--spinup {args.spinup} --window-steps {args.window_steps} --np {args.np} "
                   f"--bond-kernels {args.bond_kernels}",
        "scene": str(SCENE.relative_to(ROOT)),
        "changes": {"domain": BOX, "plate": {"solid_layers": THESIS["solid_layers"]},
                    "solid": {"fracture_energy": THESIS["fracture_energy"]},
                    "coupling": {"spinup_windows": args.spinup},
                    "flow": {"initial_state": "the shipped state resampled onto the box"}},
        "machine": {"cores": os.cpu_count(), "note": "2 cores shared with other jobs",
                    "load_average_1min_start": os.getloadavg()[0]},
        **cost, "runs": [run_once(args, w, k) for w in steps for k in kernels],
    }
    result["machine"]["load_average_1min_end"] = os.getloadavg()[0]
    result["solid_speedup_of_stencil"] = speedups(result["runs"])
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0 if all(r["error"] is None for r in result["runs"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
