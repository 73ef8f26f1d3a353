"""Benchmark of the immersed-boundary option: cost, exchange round trip, multidirect iterations,
and (``--turbulent``) the turbulent channel over a rigid IBM plate against the rigid wall.

Parts (JSON in ``benchmarks/results/ibm.json``, figures beside it):

- ``cost``: CPU time per pimpleFoam step with the option (markers in 5 of 45 cell layers, the
  thesis's 12/108) against the same mesh without it, for the predictor variants and iteration
  counts; the runs alternate so that machine noise hits both alike.
- ``exchange``: round trip MARKERS -> FORCES for 1e5 markers between the Python coupler and the
  C++ channel (``ibmExchangeEcho``, the option's own protocol code without a flow solve).
- ``multidirect``: laminar plate at Re 20: no-slip residual and momentum imbalance against the
  number of multidirect iterations.
- ``turbulent``: bulk Re 4500, reduced box of the rigid-channel benchmark with a 5-cell plate,
  started from the shipped rigid-channel state; u+ against z+ at the IBM wall against the rigid
  top wall and the rigid-channel benchmark; wall shear stresses.

Usage::

    python benchmarks/bench_ibm.py [--parts cost,exchange,multidirect] [--turbulent]
    python benchmarks/bench_ibm.py --parts "" --turbulent --cells-per-height 56 \
        --run-dir runs/ibm_re4500_56 --end-time 25
"""

from __future__ import annotations

import argparse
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

from coupler.case import write_case
from coupler.foam import foam_environment, read_ibm_forces, run_case
from coupler.foamio import list_time_directories, read_scalar_entry
from coupler.protocol import Forces, Hello, Kind, Markers
from coupler.scene import scene_from_dict
from coupler.transport import FileChannel, SocketListener

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
STATE = ROOT / "workflows" / "states" / "channel_re4500_reduced.npz"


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
    variants = {
        "plain": None,
        "ibm_solve_3": {"iterations": 3, "predictor": "solve"},
        "ibm_jacobi_3": {"iterations": 3, "predictor": "jacobi"},
        "ibm_solve_1": {"iterations": 1, "predictor": "solve"},
    }
    per_step: dict[str, list[float]] = {k: [] for k in variants}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for name, plate in variants.items():
                raw = _box(plate)
                raw["time"]["end_time"] = steps * 0.004
                raw["time"]["max_courant"] = 1.0
                scene = scene_from_dict(raw)
                case = Path(tmp) / f"{name}_{r}"
                write_case(scene, case)
                run_case(case, stream=None)
                per_step[name].append(_cpu_per_step(case / "log.pimpleFoam", skip))
                print(f"[cost] {name} round {r}: {per_step[name][-1] * 1e3:.1f} ms per step")
    plain = statistics.median(per_step["plain"])
    cells = 48 * 24 * 45
    return {
        "cells": cells,
        "markers": 48 * 24 * 5,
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
                channel = listener.accept(alive=lambda p=proc: p.poll() is None)
            else:
                channel = FileChannel(Path(tmp) / "ex", timeout=30)
                proc = subprocess.Popen([echo, "-file", str(Path(tmp) / "ex")], env=env,
                                        stdout=log, stderr=subprocess.STDOUT)
            channel.receive()
            channel.send(Kind.HELLO, Hello(3, 1, 0.0, "bench").encode())
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                channel.send(Kind.MARKERS, markers.parts())
                kind, payload = channel.receive()
                forces = Forces.decode(payload)
                times.append(time.perf_counter() - t0)
                assert kind == Kind.FORCES and len(forces.forces) == n
            np.testing.assert_array_equal(forces.forces, markers.velocities)  # echoed exactly
            try:
                channel.send(Kind.STOP)
                channel.receive()
            except Exception:
                print((Path(tmp) / "echo.log").read_text()[-3000:])
                raise
            proc.wait(30)
            channel.close()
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
            last = list_time_directories(case)[-1][1]
            g = read_scalar_entry(last / "uniform" / "momentumSourceProperties", "gradient")
            rows.append({"iterations": n, "residual": float(forces[-1, 4]),
                         "force_x": float(forces[-1, 1]), "pressure_gradient": g,
                         "cpu_s_per_step": _cpu_per_step(case / "log.pimpleFoam", 5),
                         "wall_s": wall})
            print(f"[multidirect] N_s = {n}: residual {rows[-1]['residual']:.2e}")
    return {"scene": "laminar plate Re 20, 8 x 4 x 36, Co 0.9", "rows": rows}


def _u_plus_comparison(run_dir: Path, dx: float, nu: float, tau_plate: float, tau_top: float,
                       plate: float = 0.125, lz: float = 1.125,
                       wall_below_top_marker: float = 0.03) -> dict:
    """u+(z+) at the IBM wall against the same run's rigid top wall, for z+ <= 30.

    The IBM wall sits ``wall_below_top_marker`` dx below the top marker layer (z = h_p - dx/2;
    the laminar fit of tests/test_ibm_plate.py), u_tau from each wall's own stress (the plate's
    force, the momentum balance for the top). The IBM side is interpolated onto the top wall's
    z+; points below the first fluid cell above the plate are left out (no extrapolation).
    """
    import h5py

    with h5py.File(run_dir / "postProcessing" / "erosim_stats" / "stats.h5", "r") as h:
        z, u = h["profiles/z"][:], h["profiles/U_mean"][:]
    wall = plate - (0.5 + wall_below_top_marker) * dx
    ut_plate, ut_top = math.sqrt(tau_plate), math.sqrt(tau_top)
    above = z > plate
    zp_plate, up_plate = (z[above] - wall) * ut_plate / nu, u[above] / ut_plate
    order = np.argsort(lz - z)
    zp_top, up_top = ((lz - z) * ut_top / nu)[order], (u / ut_top)[order]
    keep = (zp_top <= 30.0) & (zp_top >= zp_plate.min())
    dev = np.interp(zp_top[keep], zp_plate, up_plate) / up_top[keep] - 1.0
    return {"wall_z": wall, "z_plus": zp_top[keep].tolist(), "relative_deviation": dev.tolist(),
            "max_abs_deviation": float(np.abs(dev).max()) if dev.size else None}


def part_turbulent(run_dir: Path, end_time: float, nranks: int,
                   cells_per_height: int = 40) -> dict:
    """Turbulent channel over a rigid IBM plate, against the rigid top wall of the same run.

    40 cells per channel height: the reduced box of the rigid benchmark (1.2 x 0.6 x 1.125,
    dx+ = 8). Other resolutions take the box 1.25 x 0.625 x 1.125 (whole cells for 48, 56, 64)
    and start from the shipped state resampled onto the channel above the plate.
    """
    from coupler.case import resample_state
    from coupler.stats import run_stats

    n = cells_per_height
    raw = _box({"iterations": 3, "predictor": "solve"})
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
    raw["time"] = {"end_time": end_time, "max_courant": 0.5, "initial_dt": 0.005,
                   "max_dt": 0.02, "write_interval": 1.0}
    scene = scene_from_dict(raw)
    if not (run_dir / "erosim_case.json").exists():
        write_case(scene, run_dir, nranks=nranks)
    run_case(run_dir, nranks=nranks, report_every=60)
    times = [t for t, _ in list_time_directories(run_dir) if t > 0]
    t_from = times[len(times) // 3]
    summary = run_stats(run_dir, t_start=t_from)
    forces = read_ibm_forces(run_dir)
    late = forces[forces[:, 0] >= t_from]
    area = lx * ly
    tau_ibm = float(np.mean(late[:, 1]) / area)
    # the same run's rigid top wall, from the momentum balance of the fluid above the plate:
    # G x (fluid height 1) = tau_plate + tau_top
    g = summary["pressure_gradient"]
    out = {"run_dir": str(run_dir), "cells_per_height": n, "averaged_from": t_from,
           "statistics": summary, "tau_w_ibm_from_force": tau_ibm,
           "tau_w_top_from_balance": g - tau_ibm,
           "ibm_over_top_wall": tau_ibm / (g - tau_ibm),
           "u_plus_ibm_vs_top": _u_plus_comparison(run_dir, 1.0 / n, summary["nu"], tau_ibm,
                                                   g - tau_ibm)}
    if n == 40:
        out["rigid_channel"] = json.loads((RESULTS / "channel_re4500.json").read_text())[
            "statistics"]
    print(f"[turbulent] {n} cells per height: plate tau_w {tau_ibm:.4e}, top wall "
          f"{g - tau_ibm:.4e}, ratio {tau_ibm / (g - tau_ibm):.4f}")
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
    args = parser.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    out_path = RESULTS / "ibm.json"
    result = json.loads(out_path.read_text()) if out_path.exists() else {}
    parts = {"cost": part_cost, "exchange": part_exchange, "multidirect": part_multidirect}
    for name in filter(None, args.parts.split(",")):
        result[name] = parts[name]()
        out_path.write_text(json.dumps(result, indent=2) + "\n")
    if args.turbulent:
        key = "turbulent" if args.cells_per_height == 40 else \
            f"turbulent_{args.cells_per_height}"
        result[key] = part_turbulent(Path(args.run_dir), args.end_time, args.np,
                                     args.cells_per_height)
    result["date"] = time.strftime("%Y-%m-%d %H:%M")
    out_path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"[bench] wrote {out_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
