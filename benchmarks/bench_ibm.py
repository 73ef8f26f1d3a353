"""Benchmark of the immersed-boundary option: cost, exchange round trip, multidirect iterations,
and (``--turbulent``) the turbulent channel over a rigid IBM plate against the rigid wall.

Parts (JSON in ``benchmarks/results/ibm.json``, figures beside it):

- ``cost``: CPU time per pimpleFoam step with the option (markers in 5 of 45 cell layers, the
  thesis's 12/108) against the same mesh without it, for the predictor variants and iteration
  counts; the runs alternate so that machine noise hits both alike.
- ``exchange``: round trip MARKERS -> FORCES for 1e5 markers between the Python coupler and the
  C++ link (``ibmExchangeEcho``, the option's own protocol code without a flow solve).
- ``multidirect``: laminar plate at Re 20: no-slip residual and momentum imbalance against the
  number of multidirect iterations.
- ``turbulent``: bulk Re 4500, reduced box of the rigid-channel benchmark with a 5-cell plate,
  started from the shipped rigid-channel state; u+ against z+ at the IBM wall against the rigid
  top wall and the rigid-channel benchmark; wall shear stresses.
- ``--budget CASE --average-from T [--budget-name NAME]`` (key ``budget_<NAME>``, default
  CASE's folder name): the momentum budget of
  any plate case already run (a coupled one's spin-up too): the plate/top-wall stress ratio
  from t = T on with its standard error (``plate_stress_ratio``), and at each written time
  after T the bottom wall's share of the lower boundary's stress and the plane-mean streamwise
  velocity of every cell layer inside the plate (``momentum_balance``, ``plate_layers``), their
  means with the snapshots' standard error (``benchmarks/wall_at_rest.py`` pools the coupled
  scenes' budgets at rest and draws them).

Usage::

    python benchmarks/bench_ibm.py [--parts cost,exchange,multidirect] [--turbulent]
    python benchmarks/bench_ibm.py --parts "" --turbulent --cells-per-height 56 \
        --run-dir runs/ibm_re4500_56 --end-time 25
    python benchmarks/bench_ibm.py --parts "" --budget CASE --average-from 15
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import re
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from coupler.exchange.protocol import Forces, Hello, Kind, Markers, write_marker_file
from coupler.exchange.transport import FileLink, SocketListener
from coupler.foam.case import MARKER_FILE, write_case
from coupler.foam.fields import read_scalar_entry
from coupler.foam.records import read_ibm_forces
from coupler.foam.rigid_plate import plate_markers
from coupler.foam.run import foam_environment, run_case
from coupler.foam.times import time_directories
from coupler.immersed_wall.budget import (
    describe_wall_budget,
    plate_stress_ratio,
    wall_budget,
)
from coupler.scene import scene_from_dict
from coupler.timeseries import mean_with_error

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
STATE = ROOT / "workflows" / "states" / "channel_re4500_reduced.npz"
# The thesis's wall for its turbulent statistics (3.3.2, h_c = 1.0017 at dx = 1.04e-2): dx/3
# above the outermost marker layer, i.e. dx/6 below the plate surface.
THESIS_ORIGIN_ABOVE_TOP_MARKER = 1.0 / 3.0


def _box(plate: dict | None, nz: int = 45, lz: float = 1.125, steps: int = 0) -> dict:
    raw = {
        "domain": {"lx": 1.2, "ly": 0.6, "lz": lz, "nx": 48, "ny": 24, "nz": nz},
        "flow": {"reynolds_bulk": 4500.0, "initial": "thesis", "noise_amplitude": 0.1},
        "time": {"end_time": 1e6, "max_courant": 0.5, "initial_dt": 0.004, "max_dt": 0.004,
                 "write_interval": 1e6},
    }
    if plate is not None:
        raw["plate"] = {"enabled": True, "height": 0.125, **plate}
    return raw


def _cpu_per_step(log: Path, skip: int) -> float:
    times = [float(m.group(1)) for m in
             re.finditer(r"^ExecutionTime = ([0-9.eE+-]+) s", log.read_text(),
                                         re.MULTILINE)]
    if len(times) <= skip + 1:
        raise RuntimeError(f"{log}: only {len(times)} steps")
    return (times[-1] - times[skip]) / (len(times) - 1 - skip)


def part_cost(steps: int = 120, skip: int = 20, rounds: int = 2) -> dict:
    """CPU per step of the plain channel and of the 5-layer rigid plate, by predictor and
    iterations, and by which marker layers force the flow (``layers``: the top one only, as a
    coupled plate; ``held_interior_from``: and those 2 or more layers below it; every marker
    is in the file either way, the inactive ones written off)."""
    variants = {
        "plain": (None, None),
        "ibm_solve_3": ({"iterations": 3, "predictor": "solve"}, None),
        "ibm_jacobi_3": ({"iterations": 3, "predictor": "jacobi"}, None),
        "ibm_solve_1": ({"iterations": 1, "predictor": "solve"}, None),
        "ibm_jacobi_3_top_layer": ({"iterations": 3, "predictor": "jacobi"}, (1, 0)),
        "ibm_jacobi_3_held_interior_2": ({"iterations": 3, "predictor": "jacobi"}, (1, 2)),
    }
    per_step: dict[str, list[float]] = {k: [] for k in variants}
    forcing: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for name, (plate, layers) in variants.items():
                raw = _box(plate)
                raw["time"]["end_time"] = steps * 0.004
                raw["time"]["max_courant"] = 1.0
                scene = scene_from_dict(raw)
                case = Path(tmp) / f"{name}_{r}"
                write_case(scene, case)
                if plate is not None:
                    markers = plate_markers(scene, *(layers or (None,)))
                    write_marker_file(case / MARKER_FILE, markers)
                    forcing[name] = int(np.count_nonzero(markers.active))
                run_case(case, stream=None)
                per_step[name].append(_cpu_per_step(case / "log.pimpleFoam", skip))
                print(f"[cost] {name} round {r}: {per_step[name][-1] * 1e3:.1f} ms per step")
    plain = statistics.median(per_step["plain"])
    cells = 48 * 24 * 45
    return {
        "cells": cells,
        "markers": 48 * 24 * 5,
        "forcing_markers": forcing,
        "steps_timed": steps - skip - 1,
        "cpu_s_per_step": {k: statistics.median(v) for k, v in per_step.items()},
        "overhead_vs_plain": {k: statistics.median(v) / plain - 1 for k, v in per_step.items()},
        "core_us_per_cell_step_plain": plain / cells * 1e6,
    }


def part_exchange(n: int = 100_000, repeats: int = 40) -> dict:
    env = foam_environment()
    echo = shutil.which("ibmExchangeEcho", path=env["PATH"])
    if echo is None:
        raise RuntimeError("ibmExchangeEcho not built: run workflows/build_fvoptions.sh")
    rng = np.random.default_rng(0)
    markers = Markers(rng.random((n, 3)), rng.random((n, 3)), 1e-6, window_steps=1)
    out = {"markers": n, "bytes_markers": len(markers.encode()),
           "bytes_forces": 56 + 24 * n}
    for transport in ("socket", "file"):
        with tempfile.TemporaryDirectory() as tmp:
            log = (Path(tmp) / "echo.log").open("w")
            if transport == "socket":
                listener = SocketListener(Path(tmp) / "x.sock", timeout=30)
                proc = subprocess.Popen([echo, str(Path(tmp) / "x.sock")], env=env,
                                        stdout=log, stderr=subprocess.STDOUT)
                link = listener.accept(alive=lambda p=proc: p.poll() is None)
            else:
                link = FileLink(Path(tmp) / "ex", timeout=30)
                proc = subprocess.Popen([echo, "-file", str(Path(tmp) / "ex")], env=env,
                                        stdout=log, stderr=subprocess.STDOUT)
            link.receive()
            link.send(Kind.HELLO, Hello(3, 1, 0.0, "bench").encode())
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                link.send(Kind.MARKERS, markers.parts())
                kind, payload = link.receive()
                forces = Forces.decode(payload)
                times.append(time.perf_counter() - t0)
                assert kind == Kind.FORCES and len(forces.forces) == n
            np.testing.assert_array_equal(forces.forces, markers.velocities)  # echoed exactly
            try:
                link.send(Kind.STOP)
                link.receive()
            except Exception:
                print((Path(tmp) / "echo.log").read_text()[-3000:])
                raise
            proc.wait(30)
            link.close()
            log.close()
            out[transport] = {"median_ms": 1e3 * statistics.median(times),
                              "min_ms": 1e3 * min(times), "max_ms": 1e3 * max(times)}
            print(f"[exchange] {transport}: {out[transport]['median_ms']:.2f} ms median round "
                  f"trip for {n} markers")
    return out


def part_multidirect(iterations=(1, 2, 4, 8, 16, 32)) -> dict:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in iterations:
            scene = scene_from_dict({
                "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.125, "nx": 8, "ny": 4, "nz": 36},
                "flow": {"reynolds_bulk": 20.0, "initial": "laminar"},
                "time": {"end_time": 30.0, "max_courant": 0.9, "max_dt": 0.05,
                         "write_interval": 30.0},
                "plate": {"enabled": True, "height": 0.125, "iterations": n},
            })
            case = Path(tmp) / f"n{n}"
            write_case(scene, case)
            t0 = time.perf_counter()
            run_case(case, stream=None)
            wall = time.perf_counter() - t0
            forces = read_ibm_forces(case)
            last = time_directories(case)[-1][1]
            g = read_scalar_entry(last / "uniform" / "momentumSourceProperties", "gradient")
            rows.append({"iterations": n, "residual": float(forces[-1, 4]),
                         "force_x": float(forces[-1, 1]), "pressure_gradient": g,
                         "cpu_s_per_step": _cpu_per_step(case / "log.pimpleFoam", 5),
                         "wall_s": wall})
            print(f"[multidirect] N_s = {n}: residual {rows[-1]['residual']:.2e}")
    return {"scene": "laminar plate Re 20, 8 x 4 x 36, Co 0.9", "rows": rows}


@functools.lru_cache(maxsize=4)
def _mean_profile(run_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """(z, mean u) of a run's ``erosim stats`` output, read once per run."""
    import h5py

    with h5py.File(Path(run_dir) / "postProcessing" / "erosim_stats" / "stats.h5", "r") as h:
        return h["profiles/z"][:], h["profiles/U_mean"][:]


def _u_plus_profiles(run_dir: Path, dx: float, nu: float, tau_plate: float, tau_top: float,
                     plate: float, lz: float, wall_below_top_marker: float):
    """(z+, u+) above the IBM wall and (z+, u+) at the top wall, nearest point first."""

    z, u = _mean_profile(str(run_dir))
    wall = plate - (0.5 + wall_below_top_marker) * dx
    ut_plate, ut_top = math.sqrt(tau_plate), math.sqrt(tau_top)
    above = z > plate
    order = np.argsort(lz - z)
    return (wall, (z[above] - wall) * ut_plate / nu, u[above] / ut_plate,
            ((lz - z) * ut_top / nu)[order], (u / ut_top)[order])


def _u_plus_comparison(run_dir: Path, dx: float, nu: float, tau_plate: float, tau_top: float,
                       plate: float = 0.125, lz: float = 1.125,
                       wall_below_top_marker: float = 0.03, z_plus_max: float = 30.0) -> dict:
    """u+(z+) at the IBM wall against the same run's rigid top wall, for z+ <= 30.

    The IBM wall sits ``wall_below_top_marker`` dx below the top marker layer (z = h_p - dx/2;
    the laminar fit of tests/openfoam_case/test_ibm_plate.py), u_tau from each wall's own stress (the plate's
    force, the momentum balance for the top). The IBM side is interpolated onto the top wall's
    z+; points below the first fluid cell above the plate are left out (no extrapolation).
    """
    wall, zp_plate, up_plate, zp_top, up_top = _u_plus_profiles(
        run_dir, dx, nu, tau_plate, tau_top, plate, lz, wall_below_top_marker)
    keep = (zp_top <= z_plus_max) & (zp_top >= zp_plate.min())
    dev = np.interp(zp_top[keep], zp_plate, up_plate) / up_top[keep] - 1.0
    return {"wall_z": wall, "z_plus": zp_top[keep].tolist(), "relative_deviation": dev.tolist(),
            "max_abs_deviation": float(np.abs(dev).max()) if dev.size else None}


def _virtual_origin(run_dir: Path, dx: float, nu: float, tau_plate: float, tau_top: float,
                    plate: float = 0.125, lz: float = 1.125, z_plus_max: float = 30.0) -> dict:
    """The IBM wall's origin in turbulent flow: the wall position (one parameter) that brings
    the plate's u+(z+) closest (least squares in relative terms, z+ <= 30) to the top wall's.

    A diffuse wall has no sharp position; this is the virtual origin of the rough-wall
    literature, found from the mean profile. Searched from 1.5 dx below the top marker layer
    to the plate surface plus 1 dx. Returns the origin's height above the top marker layer
    (in dx) and the deviations that remain with it.
    """
    best = None
    for shift in np.arange(-1.5, 1.5 + 1e-9, 0.01):  # wall above the top marker layer, dx
        comparison = _u_plus_comparison(run_dir, dx, nu, tau_plate, tau_top, plate, lz,
                                        wall_below_top_marker=-shift, z_plus_max=z_plus_max)
        dev = np.asarray(comparison["relative_deviation"])
        if dev.size < 3:
            continue
        score = float(np.mean(dev**2))
        if best is None or score < best[0]:
            best = (score, float(shift), comparison)
    if best is None:
        return {"origin_above_top_marker_dx": None}
    score, shift, comparison = best
    return {"origin_above_top_marker_dx": round(shift, 2),
            "origin_below_plate_surface_dx": round(0.5 - shift, 2),
            "rms_deviation": math.sqrt(score), **comparison}


def _first_cells(run_dir: Path, dx: float, nu: float, tau_plate: float, tau_top: float,
                 plate: float = 0.125, lz: float = 1.125) -> dict:
    """Mean velocity at the first cell above the plate and below the top wall, and the
    distance (dx) from each cell to the wall that a linear sublayer with that wall's stress
    puts there: d = nu u_1 / tau_w (0.5 dx at the rigid wall, by its discretisation)."""

    z, u = _mean_profile(str(run_dir))
    above = int(np.argmax(z > plate))
    u_plate, u_top = float(u[above]), float(u[-1])
    return {"u_first_cell_above_plate": u_plate, "u_first_cell_below_top": u_top,
            "sublayer_distance_plate_dx": nu * u_plate / tau_plate / dx,
            "sublayer_distance_top_dx": nu * u_top / tau_top / dx}


def part_turbulent(run_dir: Path, end_time: float, nranks: int,
                   cells_per_height: int = 40, average_from: float | None = None,
                   interface_offset: float = 0.0, max_courant: float = 0.5) -> dict:
    """Turbulent channel over a rigid IBM plate, against the rigid top wall of the same run.

    40 cells per channel height: the reduced box of the rigid benchmark (1.2 x 0.6 x 1.125,
    dx+ = 8). Other resolutions take the box 1.25 x 0.625 x 1.125 (whole cells for 48, 56, 64)
    and start from the shipped state resampled onto the channel above the plate.
    """
    from coupler.channel import run_stats
    from coupler.foam.flow_state import resample_state

    n = cells_per_height
    raw = _box({"iterations": 3, "predictor": "solve", "interface_offset": interface_offset})
    state = STATE
    lx, ly = 1.2, 0.6
    if n != 40:
        lx, ly = 1.25, 0.625
        dims = [round(v * n) for v in (lx, ly, 1.125, 0.125)]
        if any(abs(v * n - round(v * n)) > 1e-9 for v in (lx, ly, 1.125, 0.125)):
            raise ValueError(f"cells_per_height = {n}: 1.25, 0.625, 1.125 and 0.125 must be "
                             "whole numbers of cells (48, 56, 64, 72, ...)")
        raw["domain"] = {"lx": lx, "ly": ly, "lz": 1.125, "nx": dims[0], "ny": dims[1],
                         "nz": dims[2]}
        run_dir.mkdir(parents=True, exist_ok=True)
        state = run_dir.parent / f"{run_dir.name}_initial.npz"
        resample_state(STATE, state, dims[0], dims[1], dims[2] - dims[3], lx, ly, 1.0)
    raw["flow"] = {"reynolds_bulk": 4500.0, "initial": "state",
                   "initial_state": str(state)}
    raw["time"] = {"end_time": end_time, "max_courant": max_courant, "initial_dt": 0.005,
                   "max_dt": 0.02, "write_interval": 1.0}
    scene = scene_from_dict(raw)
    if not (run_dir / "erosim_case.json").exists():
        write_case(scene, run_dir, nranks=nranks)
    run_case(run_dir, nranks=nranks, report_every=60)
    times = [t for t, _ in time_directories(run_dir) if t > 0]
    t_from = times[len(times) // 3] if average_from is None else average_from
    summary = run_stats(run_dir, t_start=t_from)
    forces = read_ibm_forces(run_dir)
    late = forces[forces[:, 0] > t_from + 1e-9]
    area = lx * ly
    dt = np.diff(late[:, 0], prepend=t_from)
    tau_ibm = float(np.sum(late[:, 1] * dt) / np.sum(dt) / area)  # dt-weighted, as G is
    # the same run's rigid top wall, from the momentum balance of the fluid above the plate:
    # G x (fluid height 1) = tau_plate + tau_top
    g = summary["pressure_gradient"]
    out = {"run_dir": str(run_dir), "cells_per_height": n, "interface_offset": interface_offset,
           "max_courant": max_courant,
           "averaged_from": t_from,
           "statistics": summary, "tau_w_ibm_from_force": tau_ibm,
           "tau_w_top_from_balance": g - tau_ibm,
           "ibm_over_top_wall": tau_ibm / (g - tau_ibm),
           "ratio_statistics": plate_stress_ratio(run_dir, t_from),
           "u_plus_ibm_vs_top": _u_plus_comparison(run_dir, 1.0 / n, summary["nu"], tau_ibm,
                                                   g - tau_ibm),
           "u_plus_thesis_origin": _u_plus_comparison(
               run_dir, 1.0 / n, summary["nu"], tau_ibm, g - tau_ibm,
               wall_below_top_marker=-THESIS_ORIGIN_ABOVE_TOP_MARKER),
           "u_plus_virtual_origin": _virtual_origin(run_dir, 1.0 / n, summary["nu"], tau_ibm,
                                                    g - tau_ibm)}
    if n == 40:
        out["rigid_channel"] = json.loads((RESULTS / "channel_re4500.json").read_text())[
            "statistics"]
    out["first_cells"] = _first_cells(run_dir, 1.0 / n, summary["nu"], tau_ibm, g - tau_ibm)
    origin = out["u_plus_virtual_origin"]
    out["profiles"] = {}
    for label, below in (("ibm_laminar_origin", 0.03),
                         ("ibm_thesis_origin", -THESIS_ORIGIN_ABOVE_TOP_MARKER),
                         ("ibm_virtual_origin", -origin["origin_above_top_marker_dx"])):
        _, zp, up, zt, ut = _u_plus_profiles(run_dir, 1.0 / n, summary["nu"], tau_ibm,
                                             g - tau_ibm, 0.125, 1.125, below)
        near = zp <= 100
        out["profiles"][label] = [zp[near].tolist(), up[near].tolist()]
    near = zt <= 100
    out["profiles"]["top_wall"] = [zt[near].tolist(), ut[near].tolist()]
    err = out["ratio_statistics"]
    print(f"[turbulent] {n} cells per height, t = {t_from:g}..{err['window'][1]:g}: plate "
          f"tau_w {tau_ibm:.4e}, top wall {g - tau_ibm:.4e}, ratio {tau_ibm / (g - tau_ibm):.4f} "
          f"+- {err['standard_error']:.4f} (8 batches; 4: +- {err['standard_error_4']:.4f}; "
          f"autocorrelation: +- {err['standard_error_autocorrelation']:.4f}, integral time "
          f"{err['integral_time']:.2f}, {err['time_for_1_percent_error']:.0f} time units for "
          "1 %)")
    print(f"[turbulent] u+ at z+ <= 30, origin from the laminar fit: max deviation "
          f"{out['u_plus_ibm_vs_top']['max_abs_deviation']:.3f}; the thesis's (dx/3 above the "
          f"top marker layer): {out['u_plus_thesis_origin']['max_abs_deviation']:.3f}; virtual "
          "origin "
          f"{origin['origin_below_plate_surface_dx']} dx below the plate surface: max "
          f"{origin['max_abs_deviation']:.3f}")
    return out


def part_rigid_control(run_dir: Path = ROOT / "runs" / "channel_re4500",
                       t_from: float = 35.0) -> dict:
    """The error estimate's control: both walls of the rigid channel (bench_channel.py's run,
    48 x 24 x 40) must carry the same mean stress, so their ratio must come out 1 within its
    standard error. Per written snapshot the first-cell stress nu u_1 / (dz/2) (as OpenFOAM
    applies it) of each wall, plane-averaged; the ratio's error from its autocorrelation.
    """
    from coupler.foam.fields import read_internal_field

    info = json.loads((run_dir / "erosim_case.json").read_text())["scene"]
    d = info["domain"]
    nu = 1.0 / info["flow"]["reynolds_bulk"]
    plane = d["nx"] * d["ny"]
    half = 0.5 * d["lz"] / d["nz"]
    times, ratios = [], []
    for t, folder in time_directories(run_dir):
        if t < t_from - 1e-9 or not (folder / "U").exists():
            continue
        ux = read_internal_field(folder / "U", plane * d["nz"])[:, 0]
        bottom, top = nu * ux[:plane].mean() / half, nu * ux[-plane:].mean() / half
        times.append(t)
        ratios.append(bottom / top)
    spacing = float(np.median(np.diff(times)))
    series = mean_with_error(np.asarray(ratios), spacing)
    out = {"run_dir": str(run_dir), "window": [times[0], times[-1]], "snapshots": len(times),
           "ratio_bottom_over_top": series["mean"], "standard_error": series["standard_error"],
           "integral_time": series["integral_time"], "instantaneous_sd": series["sd"],
           "deviation_in_standard_errors":
               (series["mean"] - 1.0) / series["standard_error"]}
    print(f"[rigid_control] rigid channel t = {times[0]:g}..{times[-1]:g} ({len(times)} "
          f"snapshots): bottom/top wall stress {series['mean']:.4f} +- "
          f"{series['standard_error']:.4f} (integral time {series['integral_time']:.2f})")
    return out


def plot_turbulent(result: dict, path: Path) -> Path | None:
    """u+(z+) at the IBM and the rigid top wall per resolution, and the stress ratio with its
    standard error against dx+ (the turbulent_* entries of ibm.json)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # the plates at their default interface (the offset runs are compared in the JSON)
    runs = sorted(((v["cells_per_height"], v) for k, v in result.items()
                   if k.startswith("turbulent") and isinstance(v, dict) and "profiles" in v
                   and "_offset_" not in k and "_co_" not in k), key=lambda run: run[0])
    if not runs:
        return None
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    dxp, ratio, error = [], [], []
    for (n, run), colour in zip(runs, ("C0", "C1", "C2", "C3", "C4"), strict=False):
        prof = run["profiles"]
        left.semilogx(*prof["top_wall"], "-", color=colour, lw=1, label=f"{n} cells: rigid top")
        left.semilogx(*prof["ibm_virtual_origin"], "o", color=colour, ms=4, mfc="none",
                      label=f"{n}: IBM, virtual origin")
        left.semilogx(*prof["ibm_laminar_origin"], "x", color=colour, ms=4,
                      label=f"{n}: IBM, laminar origin")
        if "ibm_thesis_origin" in prof:
            left.semilogx(*prof["ibm_thesis_origin"], "+", color=colour, ms=6,
                          label=f"{n}: IBM, thesis origin (dx/3)")
        dxp.append(math.sqrt(run["tau_w_top_from_balance"]) / run["statistics"]["nu"] / n)
        ratio.append(run["ratio_statistics"]["ratio"])
        error.append(run["ratio_statistics"]["standard_error"])
    left.set(xlabel="z+", ylabel="u+", xlim=(1, 100), title="mean velocity in wall units")
    left.legend(fontsize=7)
    right.errorbar(dxp, ratio, yerr=error, fmt="o", capsize=4, label="mean +- 1 standard error")
    right.axhspan(0.97, 1.03, color="0.85", label="within 3 %")
    right.set(xlabel="dx+ (top wall)", ylabel="tau_plate / tau_top",
              title="wall shear stress: IBM plate over rigid wall")
    right.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def part_budget(case: Path, t_from: float) -> dict:
    """The momentum budget of a plate case from ``t_from`` on (module docstring)."""
    out = wall_budget(case, t_from)
    print(f"[bench] {describe_wall_budget(out)}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--parts", default="cost,exchange,multidirect")
    parser.add_argument("--turbulent", action="store_true")
    parser.add_argument("--run-dir", default=str(ROOT / "runs" / "ibm_re4500"))
    parser.add_argument("--end-time", type=float, default=80.0)
    parser.add_argument("--np", type=int, default=2)
    parser.add_argument("--cells-per-height", type=int, default=40,
                        help="turbulent run's resolution (40: the reduced box; 48, 56, 64: "
                        "the box 1.25 x 0.625 x 1.125 from the resampled shipped state)")
    parser.add_argument("--interface-offset", type=float, default=None,
                        help="[plate] interface_offset of the turbulent run's plate, in cells "
                        "(given, the result key gains _offset_<value>; default 0)")
    parser.add_argument("--max-courant", type=float, default=None,
                        help="the turbulent run's Courant number (given, the result key gains "
                        "_co_<value>; default 0.5)")
    parser.add_argument("--average-from", type=float, default=None,
                        help="turbulent statistics from this time on (default: the written "
                        "times after the first third)")
    parser.add_argument("--budget", type=Path, default=None, metavar="CASE",
                        help="the momentum budget of this plate case, from --average-from on")
    parser.add_argument("--budget-name", default=None,
                        help="its result key's name: budget_<NAME> (default: CASE's folder)")
    args = parser.parse_args()
    if args.budget is not None and args.average_from is None:
        parser.error("--budget needs --average-from (the time the averages start)")
    RESULTS.mkdir(parents=True, exist_ok=True)
    out_path = RESULTS / "ibm.json"
    result = json.loads(out_path.read_text()) if out_path.exists() else {}
    parts = {"cost": part_cost, "exchange": part_exchange, "multidirect": part_multidirect,
             "rigid_control": part_rigid_control}
    for name in filter(None, args.parts.split(",")):
        result[name] = parts[name]()
        out_path.write_text(json.dumps(result, indent=2) + "\n")
    if args.turbulent:
        key = "turbulent" if args.cells_per_height == 40 else \
            f"turbulent_{args.cells_per_height}"
        if args.interface_offset is not None:
            key += f"_offset_{args.interface_offset:g}"
        if args.max_courant is not None:
            key += f"_co_{args.max_courant:g}"
        result[key] = part_turbulent(Path(args.run_dir), args.end_time, args.np,
                                     args.cells_per_height, args.average_from,
                                     args.interface_offset or 0.0, args.max_courant or 0.5)
    if args.budget is not None:
        name = args.budget_name or args.budget.name
        result[f"budget_{name}"] = part_budget(args.budget, args.average_from)
    figure = plot_turbulent(result, RESULTS / "ibm_turbulent.png")
    if figure is not None:
        print(f"[bench] wrote {figure}")
    result["date"] = time.strftime("%Y-%m-%d %H:%M")
    out_path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"[bench] wrote {out_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
