"""The reduced erosion box with the thesis's solid lattice under the 45-cell fluid.

The plate has the thesis's lattice, ``[plate] solid_layers = 12`` (12 + 2 layers of 1.04e-2 L0,
2.4 particles per fluid cell), and the thesis's fracture energy G0 = 1.32e-3 J/m^2, as
``workflows/scenes/channel_erosion_reduced_si.toml`` has (the reduced scene with c read in SI,
the reading these runs used; until 2026-12-18 the reduced scene had the fluid's
lattice, 5 + 2 layers of 0.025 L0, and G0 = 3.17e-3 to make up for it). Its box must be a
whole number of solid spacings along x and y: the rigid channel's 1.2 x 0.6 L0 (115.2 x 57.6
spacings) becomes the nearest 1.25 x 0.625 L0, 50 x 25 x 45 cells (120 x 60 x 14 particles),
started from the shipped rigid-channel state resampled onto it (as every run here was; the
scene starts from its own state), with the loads released at once unless ``--set
coupling.load_ramp_windows=N``. A short spin-up, then coupled windows, once per window
length; per window the wall time of the fluid, the solid, the exchange and the coupler (the
history's ``timing``), and the mapping's own cost measured apart. Writes ``benchmarks/results/nonmatching.json``; the run folder
stays under ``runs/``.

With ``--bond-kernels stencil,csr`` each window length runs once per bond pass of the solid
(``[solid] bond_kernel``); ``solid_speedup_of_stencil`` is the CSR run's solid seconds per
coupled window over the stencil run's.

Window lengths compared at equal fluid time: ``--spinup-steps`` and ``--coupled-steps`` give the
spin-up and the coupled part in fluid steps (each length gets steps / window steps windows), and
each run's ``course`` holds the fluid times [T0] of its first broken bond, first detachment and
1000th eroded particle and, every 0.5 T0, the eroded particles and broken bonds so far.
``--fracture-energy`` sets the plate's G0 and ``--youngs-modulus`` its E (the flow is 7.9 times
the thesis material's shear-wave speed sqrt(E / (2.5 rho_s)); E = 500 Pa with G0 = 1.32e-2
J/m^2 keeps the thesis's critical stretch, and the flow is then 2.5 times that speed); ``--set table.key=value`` any other scene key. Each run's
``course`` also has, every 0.5 T0 and at its end, the top layer's undulation (rms of its
wall-normal displacement), its mean streamwise displacement and its strongest Fourier mode, and
``timing_s_per_window`` the windows in which no bond broke apart (``coupled_no_new_breaks``).

    nohup python benchmarks/bench_nonmatching.py [--coupled 300 | --coupled-steps 1800]
        [--spinup 50 | --spinup-steps 100] [--window-steps 2,1] [--np 2]
        [--bond-kernels stencil] [--fracture-energy 1.32e-3] [--youngs-modulus 50]
        [--damping 1000] [--background-damping 0] [--set coupling.added_mass=4.0]
        [--work runs/bench_nonmatching]
        [--output benchmarks/results/nonmatching.json] > log 2>&1 &
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np

from coupler.channel.errors import StatsError
from coupler.coupling import CoupledRun
from coupler.coupling.history import TIMING
from coupler.coupling.plate import plate_from_scene
from coupler.foam.case import write_case
from coupler.foam.flow_state import resample_state
from coupler.immersed_wall.budget import plate_stress_ratio
from coupler.scene import scene_from_dict
from peridynamics.neighbours import build_bonds

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "channel_erosion_reduced_si.toml"  # c in SI, as measured
STATE = ROOT / "workflows" / "states" / "channel_re4500_reduced.npz"
OUT = ROOT / "benchmarks" / "results" / "nonmatching.json"
BOX = {"lx": 1.25, "nx": 50, "ly": 0.625, "ny": 25}  # whole in cells and in solid spacings
THESIS = {"solid_layers": 12, "fracture_energy": 1.32e-3}


def scene_raw(work: Path, spinup: int, window_steps: int, ranks: int,
              bond_kernel: str = "stencil", changes: dict | None = None) -> dict:
    """The reduced scene with the thesis's lattice, its box and its resampled initial state
    (``changes``: per table, the keys that replace the scene's, such as ``{"solid":
    {"youngs_modulus": 500.0}}``; the fracture energy is the thesis's unless given)."""
    raw = tomllib.loads(SCENE.read_text())
    raw["solid"]["bond_kernel"] = bond_kernel
    raw["scene"]["name"] = "channel-erosion-reduced-thesis-lattice"
    raw["domain"].update(BOX)
    raw["plate"]["solid_layers"] = THESIS["solid_layers"]
    raw["solid"]["fracture_energy"] = THESIS["fracture_energy"]
    raw["coupling"].update(spinup_windows=spinup, window_steps=window_steps,
                           checkpoint_every=100, load_ramp_windows=0)  # sudden, unless --set
    raw["parallel"]["ranks"] = ranks
    for table, keys in (changes or {}).items():
        raw.setdefault(table, {}).update(keys)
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
        plate.loads(rng.normal(size=(plate.n_markers, 3)), markers, eroded, True)
    per_window = (time.perf_counter() - t0) / repeats
    t0 = time.perf_counter()
    for _ in range(repeats):  # the weights kept (no particle eroded in the window)
        markers = plate.markers(ref, ref, eroded, 2, 0.0, 1)
        plate.loads(rng.normal(size=(plate.n_markers, 3)), markers, eroded, True)
    kept = (time.perf_counter() - t0) / repeats
    bonds = build_bonds(plate.body, plate.material)
    return {"particles": int(plate.body.n_particles), "markers": int(plate.n_markers),
            "bonds": int(bonds.n_bonds), "weights": int(plate.mapping.weights.nnz),
            "lattice": plate.lattice.describe(),
            "mapping_s_per_window_after_erosion": per_window,
            "mapping_s_per_window": kept}


def surface_shape(h: h5py.File, rows: np.ndarray) -> list[dict]:
    """The top layer's shape at history rows ROWS, in solid spacings: the rms of its wall-normal
    displacement about its mean (the undulation), its mean streamwise displacement (the shear
    deflection) and the wave numbers (along x, along y; in waves per box length) of the
    undulation's strongest Fourier mode."""
    static = h["static"]
    spacing = float(static.attrs["solid_spacing"] * static.attrs["L0"])
    top = static["reference_positions"][:][static["surface"][:]]
    ix = np.rint((top[:, 0] - top[:, 0].min()) / spacing).astype(int)
    iy = np.rint((top[:, 1] - top[:, 1].min()) / spacing).astype(int)
    shape = []
    for k in rows:
        d = h["surface_displacement"][int(k)] / spacing
        w = np.zeros((ix.max() + 1, iy.max() + 1))
        w[ix, iy] = d[:, 2] - d[:, 2].mean()
        power = np.abs(np.fft.rfft2(w)) ** 2
        power[0, 0] = 0.0
        kx, ky = np.unravel_index(int(np.argmax(power)), power.shape)
        kx = kx if kx <= w.shape[0] // 2 else kx - w.shape[0]
        shape.append({"undulation_rms": float(w.std()), "mean_x": float(d[:, 0].mean()),
                      "strongest_wave": [int(kx), int(ky)]})
    return shape


def detached_depths(h: h5py.File, count: int = 100) -> dict:
    """Where the first ``count`` detached particles sat: per layer from the top (0: the
    initial surface), counted in solid spacings below the top layer's rest position."""
    static = h["static"]
    # the thickness axis: y of a plane-strain plate (its history's solid_shape has two axes)
    axis = 1 if len(static.attrs["solid_shape"]) == 2 else 2
    z = static["reference_positions"][:, axis]
    spacing = float(static.attrs["solid_spacing"]) * float(static.attrs["L0"])  # m
    first = h["detachments"][:count, 2].astype(np.int64)
    depth = np.rint((z.max() - z[first]) / spacing).astype(np.int64)
    layers = int(np.rint((z.max() - z.min()) / spacing)) + 1
    return {"particles": int(first.size),
            "by_layer_from_top": np.bincount(depth, minlength=layers).tolist(),
            "mean_depth_spacings": float(depth.mean()) if depth.size else None}


def stress_ratios(case: Path, spans: dict[str, tuple[float, float | None]]) -> dict:
    """The plate's streamwise drag over the top wall's stress (from the momentum balance, step
    by step) with its standard error, per named span of fluid time [T0]; None where a span is
    too short for an error. The wall stresses of this box stay correlated for 3-5 T0
    (docs/results.md, the IBM wall), so over a span of a few T0 the error is a lower bound:
    ``span_T0`` says how long each was."""
    out: dict[str, dict | None] = {}
    for name, (start, end) in spans.items():
        try:
            r = plate_stress_ratio(case, start, end)
        except StatsError:
            out[name] = None
            continue
        out[name] = {k: r[k] for k in ("window", "ratio", "standard_error", "integral_time",
                                       "tau_plate", "tau_top")}
        out[name]["span_T0"] = r["window"][1] - r["window"][0]
    return out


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
        # every 0.5 T0 and the last window, each once
        rows = np.unique(np.append(np.searchsorted(time_t0, np.arange(0.5, time_t0[-1], 0.5)),
                                   len(time_t0) - 1))
        rows = rows[rows < len(time_t0)]
        shapes = surface_shape(h, rows)
        depths = detached_depths(h) if h["detachments"].shape[0] else None
    parts = {name: timing[:, getattr(TIMING, name)] for name in TIMING._fields}
    new_breaks = np.diff(bonds, prepend=0)

    def mean(mask: np.ndarray) -> dict:
        m = {k: float(v[mask].mean()) if mask.any() else None for k, v in parts.items()}
        if mask.any():
            m["solid_exchange_coupler_over_fluid"] = \
                (m["solid"] + m["exchange"] + m["coupler"]) / m["fluid"]
        return m

    scale = float(np.abs(force).max())

    def first(reached: np.ndarray) -> float | None:
        k = np.flatnonzero(reached)
        return float(time_t0[k[0]]) if k.size else None

    course = {  # the run's course in fluid time [T0], to compare window lengths and plates
        "first_broken_bond_T0": first(bonds > 0), "first_detachment_T0": first(eroded > 0),
        "eroded_1000_T0": first(eroded >= 1000),
        "at_T0": [{"time": float(time_t0[k]), "eroded": int(eroded[k]),
                   "bonds_broken": int(bonds[k]), **shape}
                  for k, shape in zip(rows, shapes)],
        "surface_in": "solid spacings (undulation_rms, mean_x); strongest_wave in waves per "
                      "box length along x and y",
        "first_detached": depths}
    first_coupled = int(np.flatnonzero(coupled)[0]) if coupled.any() else None
    start = None if first_coupled is None else \
        (float(time_t0[first_coupled - 1]) if first_coupled else 0.0)  # coupling began [T0]
    broke, detached = course["first_broken_bond_T0"], course["first_detachment_T0"]
    spans = {"spinup_from_0.5_T0": (0.5, start if start is not None else float(time_t0[-1]))}
    if start is not None:
        spans["coupled_before_first_broken_bond"] = (start, broke)
        spans["coupled_before_first_detachment"] = (start, detached)
    return {
        "windows": len(timing), "coupled_windows": int(coupled.sum()),
        "coupling_began_T0": start,
        "fluid_time_T0": [float(time_t0[0]), float(time_t0[-1])],
        # the solid's window costs more while bonds break by the ten thousand (the plate torn
        # through): the coupled windows in which none broke are its intact plate's cost
        "timing_s_per_window": {"spinup": mean(~coupled), "coupled": mean(coupled),
                                "coupled_no_new_breaks": mean(coupled & (new_breaks == 0))},
        "eroded_at_end": int(eroded[-1]), "bonds_broken_at_end": int(bonds[-1]),
        "residual_median_coupled": float(np.median(residual[coupled])) if coupled.any()
        else None,
        "action_reaction_max_relative": float(
            np.abs(solid_load[:, :2] - force[:, :2]).max() / scale),
        "course": course,
        # the plate's whole streamwise drag (form drag included) over the rigid top wall's
        # stress: G h = tau_plate + tau_top per step (coupler.immersed_wall.budget)
        "stress_ratio": stress_ratios(case, spans),
    }


def scene_changes(args: argparse.Namespace) -> dict:
    """The scene keys the command line sets, per table (those not given keep the scene's):
    the ``[solid]`` options, then every ``--set table.key=value`` (a TOML value)."""
    given = {"fracture_energy": args.fracture_energy, "damping": args.damping,
             "background_damping": args.background_damping,
             "youngs_modulus": args.youngs_modulus}
    changes: dict = {"solid": {k: v for k, v in given.items() if v is not None}}
    for item in args.set:
        name, sep, value = item.partition("=")
        table, dot, key = name.strip().partition(".")
        if not (sep and dot and key):
            raise SystemExit(f"--set {item!r}: expected table.key=value, such as "
                             "coupling.added_mass=0.0")
        try:
            changes.setdefault(table, {})[key] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError as exc:
            raise SystemExit(f"--set {item!r}: {value.strip()!r} is not a TOML value ({exc})")
    return {table: keys for table, keys in changes.items() if keys}


def recorded_changes(args: argparse.Namespace) -> dict:
    """What this run changed in the scene, per table, for the JSON."""
    changes = {"domain": BOX, "plate": {"solid_layers": THESIS["solid_layers"]},
               "solid": {"fracture_energy": THESIS["fracture_energy"]},
               "coupling": {"spinup_windows": args.spinup} if args.spinup_steps is None
               else {"spinup_steps": args.spinup_steps},
               "flow": {"initial_state": "the shipped state resampled onto the box"}}
    for table, keys in scene_changes(args).items():
        changes.setdefault(table, {}).update(keys)
    return changes


def run_once(args: argparse.Namespace, window_steps: int, bond_kernel: str) -> dict:
    """One coupled run at ``window_steps``; its costs and course (an instability is a result)."""
    work = args.work / f"window_steps_{window_steps}_{bond_kernel}"
    work.mkdir(parents=True, exist_ok=True)
    case = work / "case"
    if case.exists():  # an earlier run's times and history would be continued, not redone
        shutil.rmtree(case)
    spinup = args.spinup if args.spinup_steps is None else \
        max(1, round(args.spinup_steps / window_steps))
    coupled = args.coupled if args.coupled_steps is None else \
        max(1, round(args.coupled_steps / window_steps))
    raw = scene_raw(work, spinup, window_steps, args.np, bond_kernel, scene_changes(args))
    write_case(scene_from_dict(raw), case, nranks=args.np)
    t0 = time.perf_counter()
    ended, error = None, None
    try:
        ended = CoupledRun(case, nranks=args.np).run(
            max_windows=spinup + coupled).ended_by
    except (RuntimeError, OSError, ValueError) as exc:  # an instability is a result here
        error = f"{type(exc).__name__}: {exc}"
    return {"window_steps": window_steps, "bond_kernel": bond_kernel,
            "wall_s": time.perf_counter() - t0,
            "ended_by": ended, "error": error,
            **(summarise(case, spinup) if (case / "history.h5").exists() else {})}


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
    parser.add_argument("--coupled-steps", type=int, default=None,
                        help="coupled fluid steps instead of windows (as --spinup-steps)")
    parser.add_argument("--spinup-steps", type=int, default=None,
                        help="spin-up in fluid steps instead, the same fluid time for every "
                             "window length (windows: steps / window steps, rounded)")
    parser.add_argument("--fracture-energy", type=float, default=None,
                        help="G0 [J/m^2] of the plate (default: the thesis's 1.32e-3)")
    parser.add_argument("--damping", type=float, default=None,
                        help="the solid's damping c [kg/(m^3 s)] (default: the scene's 1000)")
    parser.add_argument("--background-damping", type=float, default=None,
                        help="the solid's absolute damping c_b [kg/(m^3 s)] (default: 0)")
    parser.add_argument("--youngs-modulus", type=float, default=None,
                        help="the solid's E [Pa] (default: the thesis's 50; the shear-wave speed "
                             "sqrt(E / (2.5 rho_s)) against U0 sets whether the wall undulates)")
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                        help="any other scene key, such as coupling.added_mass=0.0 (repeatable)")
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
        "command": "python benchmarks/bench_nonmatching.py " + " ".join(sys.argv[1:]),
        "scene": str(SCENE.relative_to(ROOT)),
        "changes": recorded_changes(args),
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
