"""Benchmark: turbulent rigid-wall channel at bulk Re 4500 in the reduced box.

Runs (or continues) the scene ``workflows/scenes/channel_re4500_reduced.toml`` from eq. 4.18,
finds when the driving pressure gradient becomes statistically steady, averages from there, and
writes ``benchmarks/results/channel_re4500.json`` with Re_tau, u+ and rms deviations from the
Moser-Kim-Mansour data, the cost in core-microseconds per cell per step and the wall time to the
steady state; copies the figures beside it, and saves the final flow state to
``workflows/states/channel_re4500_reduced.npz`` for scenes that start from turbulence.

Usage::

    python benchmarks/bench_channel.py [--run-dir runs/channel_re4500] [--np 2] [--analyse-only]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np

from coupler.channel import run_stats
from coupler.foam.case import write_case
from coupler.foam.flow_state import save_state
from coupler.foam.run import run_case
from coupler.foam.times import time_directories
from coupler.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"


def parse_log(log: Path) -> dict[str, np.ndarray]:
    """Per time step: simulated time, applied pressure gradient, wall clock (s)."""
    t, g, clock = [], [], []
    current_g = np.nan
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("Time = "):
            t.append(float(line.split()[2]))
            g.append(np.nan)
            clock.append(np.nan)
        elif "pressure gradient = " in line and t:
            current_g = float(line.rsplit("=", 1)[1])
            g[-1] = current_g
        elif line.startswith("ExecutionTime") and t:
            m = re.search(r"ClockTime = ([0-9.eE+-]+)", line)
            clock[-1] = float(m.group(1)) if m else np.nan
    return {"time": np.array(t), "gradient": np.array(g), "clock": np.array(clock)}


def steady_state_time(t: np.ndarray, g: np.ndarray, window: float = 10.0,
                      tolerance: float = 0.10) -> float:
    """First time after which every ``window``-long mean of G stays within ``tolerance`` of the
    mean over the second half of the run (10%: the minimal box's G wanders by about 5% over
    10 time units even when statistically steady)."""
    reference = np.nanmean(g[t >= 0.5 * (t[0] + t[-1])])
    edges = np.arange(t[0], t[-1] - window + 1e-12, window / 2)
    means = np.array([np.nanmean(g[(t >= a) & (t < a + window)]) for a in edges])
    ok = np.abs(means / reference - 1.0) <= tolerance
    for i in range(len(ok)):
        if ok[i:].all():
            return float(edges[i])
    return float(t[-1])


def mean_profile_deviation_with_gradient_u_tau(stats_h5: Path, z_plus_max: float = 30.0) -> dict:
    """Max |u+ - U+_MKM| / U+_MKM for z+ <= 30 with u_tau = sqrt(G h) from the momentum balance
    (exact for the mean wall stress; the wall-gradient fit is biased on a coarse grid)."""
    import h5py

    from coupler.channel import load_mkm_chan180

    mkm = load_mkm_chan180()
    with h5py.File(stats_h5) as h5:
        z, u = h5["profiles/z"][:], h5["profiles/U_mean"][:]
        nu = float(h5.attrs["nu"])
        g = float(h5.attrs["pressure_gradient"])
        bottom, top = float(h5.attrs["bottom_z"]), float(h5.attrs["top_z"])
    h = 0.5 * (top - bottom)
    u_tau = np.sqrt(g * h)
    out = {"u_tau_from_G": u_tau, "re_tau_from_G": u_tau * h / nu}
    for name, d in (("bottom", z - bottom), ("top", top - z)):
        sel = (d > 0) & (d <= h)
        zp, up = d[sel] * u_tau / nu, u[sel] / u_tau
        keep = zp <= z_plus_max
        ref = np.interp(zp[keep], mkm.z_plus, mkm.u_plus)
        out[f"u_plus_max_rel_dev_{name}"] = float(np.max(np.abs(up[keep] / ref - 1)))
    return out


def plot_history(t: np.ndarray, g: np.ndarray, t_steady: float, re: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(t, g, lw=0.8, label="applied mean pressure gradient")
    late = g[t > t[0] + 0.05 * (t[-1] - t[0])]
    ax.set_ylim(0, 1.3 * np.nanmax(late))
    ax.axhline(12.0 / re, color="k", ls=":", label="laminar 12/Re")
    ax.axvline(t_steady, color="r", ls="--", label=f"steady from t = {t_steady:g}")
    ax.set_xlabel("t U_b / h_c [-]")
    ax.set_ylabel("-dp/dx h_c / (rho U_b^2) [-]")
    ax.set_title(f"Turbulent channel, Re_b = {re:g}: transition and steady state")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default=str(ROOT / "workflows/scenes/channel_re4500_reduced.toml"))
    parser.add_argument("--run-dir", default=str(ROOT / "runs/channel_re4500"))
    parser.add_argument("--np", type=int, default=2)
    parser.add_argument("--analyse-only", action="store_true", help="analyse an existing run")
    parser.add_argument("--state-out", default=str(ROOT / "workflows/states/channel_re4500_reduced.npz"))
    parser.add_argument("--name", default="channel_re4500")
    args = parser.parse_args()

    scene = load_scene(args.scene)
    case = Path(args.run_dir)
    wall0 = time.monotonic()
    if not args.analyse_only:
        if not (case / "erosim_case.json").exists():
            write_case(scene, case, nranks=args.np)
        run_case(case, nranks=args.np, report_every=30.0)
    log = parse_log(case / "log.pimpleFoam")
    t, g, clock = log["time"], log["gradient"], log["clock"]
    t_steady = steady_state_time(t, g)
    written = [tw for tw, _ in time_directories(case) if tw > 0]
    t_avg = min((tw for tw in written if tw >= t_steady), default=written[len(written) // 2])
    RESULTS.mkdir(parents=True, exist_ok=True)
    summary = run_stats(case, t_start=t_avg, output=case / "postProcessing/erosim_stats/stats.h5")
    for fig in ("u_plus", "rms_plus", "shear_stress"):
        src = case / "postProcessing/erosim_stats" / f"{fig}.png"
        if src.exists():
            shutil.copyfile(src, RESULTS / f"{args.name}_{fig}.png")
    plot_history(t, g, t_steady, scene["flow"]["reynolds_bulk"], RESULTS / f"{args.name}_history.png")

    valid = np.isfinite(clock)
    steps = int(valid.sum())
    wall = float(clock[valid][-1] - clock[valid][0]) if steps > 1 else float("nan")
    nranks = int(json.loads((case / "erosim_case.json").read_text()).get("ranks", args.np))
    cost = wall * nranks / max(steps - 1, 1) / scene.ncells * 1e6
    i_steady = int(np.searchsorted(t, t_steady))
    wall_to_steady = float(clock[min(i_steady, len(clock) - 1)]) if steps else float("nan")
    latest = time_directories(case)[-1][1].name
    Path(args.state_out).parent.mkdir(parents=True, exist_ok=True)
    save_state(case, latest, Path(args.state_out))

    d = scene["domain"]
    result = {
        "benchmark": "turbulent rigid channel, Moser-Kim-Mansour comparison",
        "scene": os.path.relpath(args.scene, ROOT),
        "reynolds_bulk": scene["flow"]["reynolds_bulk"],
        "box": [d["lx"], d["ly"], d["lz"]],
        "grid": [d["nx"], d["ny"], d["nz"]],
        "cells": scene.ncells,
        "ranks": nranks,
        "steps_in_log": steps,
        "simulated_time": [float(t[0]), float(t[-1])],
        "steady_from_time": t_steady,
        "averaging_from_time": t_avg,
        "wall_time_to_steady_s": wall_to_steady,
        "wall_time_log_s": wall,
        "cost_core_us_per_cell_step": cost,
        "mean_pressure_gradient_steady": float(np.nanmean(g[t >= t_steady])),
        "statistics": summary,
        "mean_profile_with_u_tau_from_G": mean_profile_deviation_with_gradient_u_tau(
            case / "postProcessing/erosim_stats/stats.h5"),
        "state_saved": os.path.relpath(args.state_out, ROOT),
        "state_time": float(latest),
        "benchmark_wall_s": time.monotonic() - wall0,
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    out = RESULTS / f"{args.name}.json"
    out.write_text(json.dumps(result, indent=2, default=float) + "\n")
    print(f"[bench] wrote {out}: cost {cost:.2f} core-us per cell-step, steady from t = {t_steady:g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
