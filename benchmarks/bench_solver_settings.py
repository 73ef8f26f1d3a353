"""pimpleFoam's linear-solver settings for DNS: cost per step against accuracy.

The reduced rigid channel (``workflows/scenes/channel_re4500_reduced.toml``, 48 x 24 x 40 cells,
Re_b 4500) starts from the shipped turbulent state and runs ``--duration`` time units (H/U_b) under
each setting of ``system/fvSolution`` and ``system/fvSchemes``; only the dictionaries change
(and, for ``before_co0.25``, the scene's Courant number).

Accuracy: the velocity field at the end against the one of a tightly converged run (tolerances
1e-10 for p, 1e-13 for U, same time steps up to round-off), rms |U - U_ref| / U_b over the cells.
The scale it is judged on: the same difference for the earlier settings run at half the Courant
number (the time-step error over the same interval). A setting whose difference is below a tenth
of that scale changes the solution by less than its own time discretisation does: "equal
accuracy". Also the mean continuity error per step and the linear solvers' iterations.

Cost: CPU seconds per step of the master rank (``ExecutionTime`` over the steps after the first
``--discard``, mean; CPU time rather than wall time because the cores are shared), as
core-microseconds per cell-step (times the ranks), and the speed-up over the earlier template's
settings (``before``; ``template`` is the template as it is now): with ``--repeat N`` every
setting runs in N turns, each turn all settings one after the other, and the speed-up is the
median over the turns of the ratio within a turn (the machine's speed drifts between turns by
up to 1.5x on shared cores; within a turn much less).

The turbulent check (``--turbulent T``): ``before`` and ``--candidate`` (default the template)
each run T time units from the same state, writing U every 0.5; per run the friction Reynolds number from the
momentum balance (u_tau = sqrt(G h / 2), G the driving pressure gradient of every step) and the
plane- and time-mean streamwise velocity per cell layer (the two walls folded), each with its
standard error (``coupler.timeseries.mean_with_error``: integral time from the
autocorrelation). The two runs agree where their difference is below two combined standard
errors. Written under ``"turbulent"`` in the same JSON.

Writes ``benchmarks/results/solver_settings.json``; run folders stay under ``runs/``::

    python benchmarks/bench_solver_settings.py [--duration 2] [--np 2] [--only a,b]
    python benchmarks/bench_solver_settings.py --turbulent 30 --candidate NAME
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from coupler.channel.geometry import load_channel_geometry
from coupler.channel.moments import plane_moments
from coupler.foam.case import write_case
from coupler.foam.fields import read_internal_field
from coupler.foam.records import pressure_gradient_series
from coupler.foam.run import foam_environment, prepare_mesh, run_case
from coupler.foam.times import time_directories
from coupler.scene import scene_from_dict
from coupler.timeseries import mean_with_error

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "channel_re4500_reduced.toml"
STATE = ROOT / "workflows" / "states" / "channel_re4500_reduced.npz"
OUT = ROOT / "benchmarks" / "results" / "solver_settings.json"
_RE_EXEC = re.compile(r"^ExecutionTime = (\S+) s", re.MULTILINE)
_RE_CONT = re.compile(r"time step continuity errors : sum local = (\S+),")
_RE_ITER = re.compile(r"Solving for (\w+), Initial residual = \S+, Final residual = \S+, "
                      r"No Iterations (\d+)")

# Every setting is the earlier template ("before": p GAMG/DIC 1e-6 relTol 0.01, pFinal relTol 0,
# U symGaussSeidel 1e-9 one sweep per residual check, laplacian and snGrad "corrected") with the
# entries named; "template" is the template as it is now (its header says what it chose).
# Keys are dotted into system/fvSolution, or into system/fvSchemes with an "fvSchemes:" prefix.
BEFORE = {"solvers.pFinal.relTol": 0, "solvers.(U|UFinal).tolerance": 1e-9,
          "solvers.(U|UFinal).nSweeps": 1,
          "fvSchemes:laplacianSchemes.default": "Gauss linear corrected",
          "fvSchemes:snGradSchemes.default": "corrected"}
GAMG_TUNED = {"solvers.p.smoother": "GaussSeidel", "solvers.p.nCellsInCoarsestLevel": 50,
              "solvers.p.mergeLevels": 1, "solvers.p.cacheAgglomeration": "true"}
# the mesh is orthogonal: no non-orthogonal correction to compute (the same discretisation)
ORTHOGONAL = {"fvSchemes:laplacianSchemes.default": "Gauss linear orthogonal",
              "fvSchemes:snGradSchemes.default": "orthogonal"}
U_1E6 = {"solvers.(U|UFinal).tolerance": 1e-6}
P_FINAL_005 = {"solvers.pFinal.relTol": 0.05}
SWEEPS_2 = {"solvers.(U|UFinal).nSweeps": 2}
_CHANGES: dict[str, dict[str, Any]] = {
    "reference": {"solvers.p.tolerance": 1e-10, "solvers.pFinal.tolerance": 1e-10,
                  "solvers.(U|UFinal).tolerance": 1e-13},
    "before": {},
    "before_co0.25": {},  # the time-step error scale (Courant number halved)
    "u_tol_1e-6": U_1E6,
    "u_tol_1e-7": {"solvers.(U|UFinal).tolerance": 1e-7},
    "p_final_reltol_0.05": P_FINAL_005,
    "p_final_reltol_0.1": {"solvers.pFinal.relTol": 0.1},
    "p_tol_1e-5": {"solvers.p.tolerance": 1e-5, "solvers.pFinal.tolerance": 1e-5},
    "gamg_gauss_seidel": GAMG_TUNED,
    "u_1e-6_gamg_gs_p_final_0.05": {**U_1E6, **P_FINAL_005, **GAMG_TUNED},
    "u_1e-6_p_final_0.05": {**U_1E6, **P_FINAL_005},
    "u_1e-6_p_final_0.05_nsweeps_2": {**U_1E6, **P_FINAL_005, **SWEEPS_2},
    "no_momentum_predictor": {"PIMPLE.momentumPredictor": "no"},
    "orthogonal": ORTHOGONAL,
    "orthogonal_u_1e-6_p_final_0.05_nsweeps_2": {**ORTHOGONAL, **U_1E6, **P_FINAL_005,
                                                 **SWEEPS_2},
}
SETTINGS: dict[str, dict[str, Any]] = {name: {**BEFORE, **change}
                                       for name, change in _CHANGES.items()}
SETTINGS["template"] = {}
ALWAYS = ("reference", "before", "before_co0.25", "template")


def _set(dictionary: Path, dotted: str, value: Any) -> None:
    """One entry set by OpenFOAM's own foamDictionary (regex keys such as (U|UFinal) included);
    ``fvSchemes:key`` sets an entry of system/fvSchemes instead of system/fvSolution."""
    if ":" in dotted:
        name, dotted = dotted.split(":", 1)
        dictionary = dictionary.parent / name
    parts = [f'"{k}"' if "(" in k else k for k in dotted.split(".")]
    subprocess.run(["foamDictionary", str(dictionary), "-entry", "/".join(parts), "-set",
                    str(value)], check=True, capture_output=True, env=foam_environment())


def run_setting(name: str, entries: dict[str, Any], work: Path, duration: float, nranks: int,
                discard: int, write_interval: float | None = None) -> dict[str, Any]:
    """One run from the shipped state; its cost and its final field."""
    raw = tomllib.loads(SCENE.read_text())
    raw["flow"].update(initial="state", initial_state=str(STATE))
    raw["time"].update(end_time=duration, write_interval=write_interval or duration)
    if name.endswith("co0.25"):  # the one scene change: max_courant
        raw["time"]["max_courant"] = 0.25
    raw["parallel"]["ranks"] = nranks
    scene = scene_from_dict(raw, source=SCENE)
    case = work / name
    shutil.rmtree(case, ignore_errors=True)
    write_case(scene, case, nranks=nranks)
    for key, value in entries.items():
        _set(case / "system" / "fvSolution", key, value)
    prepare_mesh(case)
    t0 = time.perf_counter()
    run_case(case, nranks=nranks, stream=None)
    wall = time.perf_counter() - t0
    log = (case / "log.pimpleFoam").read_text(errors="replace")
    cpu = np.array([float(v) for v in _RE_EXEC.findall(log)])
    steps = len(cpu)
    # mean over the timed steps: ExecutionTime is printed to 0.01 s, too coarse for one step
    per_step = float((cpu[-1] - cpu[discard]) / (steps - 1 - discard)) if steps > discard + 2 \
        else float("nan")
    iterations: dict[str, list[int]] = {}
    for field, n in _RE_ITER.findall(log):
        iterations.setdefault(field, []).append(int(n))
    cells = scene["domain"]["nx"] * scene["domain"]["ny"] * scene["domain"]["nz"]
    end_time, end = time_directories(case)[-1]
    velocity = read_internal_field(case / end / "U", cells)
    return {"case": case, "cells": cells, "scene": scene,
        "entries": entries, "steps": steps, "wall_s": wall,
        "cpu_s_per_step": per_step,
        "core_us_per_cell_step": per_step * nranks / cells * 1e6,
        "iterations_per_step": {k: sum(v) / steps for k, v in iterations.items()},
        "continuity_error_mean": float(np.mean([float(v) for v in _RE_CONT.findall(log)])),
        "end_time": end_time, "velocity": velocity,
    }


def turbulent_statistics(run: dict[str, Any], skip: float) -> dict[str, Any]:
    """Re_tau (momentum balance) and the folded mean u per layer, with standard errors, over the
    run after ``skip`` time units."""
    case, scene = run["case"], run["scene"]
    d = scene["domain"]
    nu = 1.0 / scene["flow"]["reynolds_bulk"]
    times, gradient = pressure_gradient_series(case)
    keep = times > skip
    t, g = times[keep], gradient[keep]
    even = np.linspace(t[0], t[-1], len(t))  # adjustable steps: resample evenly
    g_even = np.interp(even, t, g)
    half = d["lz"] / 2
    g_stat = mean_with_error(g_even, even[1] - even[0])
    u_tau = np.sqrt(g_stat["mean"] * half)
    re_tau = u_tau * half / nu
    re_tau_se = re_tau * 0.5 * g_stat["standard_error"] / g_stat["mean"]
    geometry = load_channel_geometry(case)
    profiles, stamps = [], []
    for time_value, folder in time_directories(case):
        if time_value <= skip:
            continue
        mean, _ = plane_moments(read_internal_field(folder / "U", run["cells"]), geometry)
        planes = mean[:, 0]
        profiles.append(0.5 * (planes + planes[::-1]))  # the two walls folded
        stamps.append(time_value)
    profiles = np.array(profiles)[:, : d["nz"] // 2]
    dt = float(np.median(np.diff(stamps)))
    layers = [mean_with_error(profiles[:, k], dt) for k in range(profiles.shape[1])]
    return {"re_tau": re_tau, "re_tau_standard_error": re_tau_se,
            "u_mean": [m["mean"] for m in layers],
            "u_standard_error": [m["standard_error"] for m in layers],
            "snapshots": len(stamps), "from_time": skip}


def turbulent_check(candidate: str, duration: float, skip: float, work: Path, nranks: int
                    ) -> dict[str, Any]:
    """``before`` and ``candidate`` over ``duration`` time units from the same state."""
    out: dict[str, Any] = {"duration_time_units": duration, "averaged_after": skip,
                           "candidate": candidate, "normalisation": "u_tau from the momentum "
                           "balance, sqrt(G h/2); u in bulk units"}
    for name in ("before", candidate):
        print(f"[solver-settings] turbulent {name}: {duration:g} time units ...", flush=True)
        run = run_setting(name, SETTINGS[name], work / "turbulent", duration, nranks, 20,
                          write_interval=0.5)
        stats = turbulent_statistics(run, skip)
        stats["cpu_s_per_step"] = run["cpu_s_per_step"]
        out[name] = stats
        print(f"[solver-settings] {name}: Re_tau {stats['re_tau']:.1f} +- "
              f"{stats['re_tau_standard_error']:.1f}", flush=True)
    a, b = out["before"], out[candidate]
    diff = np.abs(np.subtract(a["u_mean"], b["u_mean"]))
    se = np.hypot(a["u_standard_error"], b["u_standard_error"])
    out["u_difference_over_combined_se_max"] = float(np.max(diff / se))
    out["re_tau_difference_over_combined_se"] = float(
        abs(a["re_tau"] - b["re_tau"]) / np.hypot(a["re_tau_standard_error"],
                                                  b["re_tau_standard_error"]))
    out["agree_within_2_se"] = bool(out["u_difference_over_combined_se_max"] < 2
                                    and out["re_tau_difference_over_combined_se"] < 2)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="time units per run")
    parser.add_argument("--np", type=int, default=2, help="fluid ranks")
    parser.add_argument("--discard", type=int, default=20, help="first steps not timed")
    parser.add_argument("--only", default=None, help="comma-separated settings (reference, "
                        f"{', '.join(ALWAYS)} always run)")
    parser.add_argument("--repeat", type=int, default=1,
                        help="timed runs per setting, in turns (the cost is their median; the "
                        "reference and the half-Courant run, for accuracy only, run once)")
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "solver_settings")
    parser.add_argument("--output", type=Path, default=OUT)
    parser.add_argument("--turbulent", type=float, default=None, metavar="T",
                        help="only the turbulent check: 'before' and --candidate for T "
                        "time units (adds 'turbulent' to the JSON)")
    parser.add_argument("--candidate", default="template", choices=list(SETTINGS))
    parser.add_argument("--skip", type=float, default=5.0,
                        help="time units left out of the turbulent averages")
    args = parser.parse_args()
    if args.turbulent is not None:
        result = json.loads(args.output.read_text()) if args.output.exists() else {}
        result["turbulent"] = turbulent_check(args.candidate, args.turbulent, args.skip,
                                              args.work, args.np)
        result["turbulent"]["command"] = (
            f"python benchmarks/bench_solver_settings.py --turbulent {args.turbulent:g} "
            f"--candidate {args.candidate} --skip {args.skip:g} --np {args.np}")
        args.output.write_text(json.dumps(result, indent=2) + "\n")
        t = result["turbulent"]
        print(f"[solver-settings] turbulent: u differs by at most "
              f"{t['u_difference_over_combined_se_max']:.2f} combined standard errors, Re_tau by "
              f"{t['re_tau_difference_over_combined_se']:.2f}; wrote {args.output}")
        return 0
    names = list(SETTINGS)
    if args.only:
        wanted = set(args.only.split(",")) | set(ALWAYS)
        unknown = wanted - set(SETTINGS)
        if unknown:
            parser.error(f"--only: unknown settings {sorted(unknown)}; known: {names}")
        names = [n for n in names if n in wanted]
    runs: dict[str, dict[str, Any]] = {}
    costs: dict[str, list[float]] = {name: [] for name in names}
    for turn in range(max(1, args.repeat)):
        for name in names:
            if turn and name in ("reference", "before_co0.25"):
                continue
            print(f"[solver-settings] {name} (turn {turn + 1}) ...", flush=True)
            r = run_setting(name, SETTINGS[name], args.work, args.duration, args.np,
                            args.discard)
            runs.setdefault(name, r)
            costs[name].append(r["cpu_s_per_step"])
            print(f"[solver-settings] {name}: {r['steps']} steps, "
                  f"{r['cpu_s_per_step'] * 1e3:.1f} ms CPU per step", flush=True)
    for name, r in runs.items():
        r["cpu_s_per_step_turns"] = costs[name]
        r["cpu_s_per_step"] = float(np.median(costs[name]))
        r["core_us_per_cell_step"] = r["cpu_s_per_step"] * args.np / r["cells"] * 1e6
    ref = runs["reference"]["velocity"]
    scale = None
    rows = {}
    for name, r in runs.items():
        for key in ("case", "scene", "cells"):
            r.pop(key)
        diff = float(np.sqrt(np.mean(np.sum((r.pop("velocity") - ref) ** 2, axis=1))))
        r["rms_difference_to_reference"] = diff
        if name == "before_co0.25":
            scale = diff
        rows[name] = r
    before_turns = rows["before"]["cpu_s_per_step_turns"]
    for name, r in rows.items():
        # per turn against the same turn's "before" (the machine's speed drifts between turns)
        turns = r["cpu_s_per_step_turns"]
        r["speedup_over_before_turns"] = [b / c for b, c in zip(before_turns, turns)]
        r["speedup_over_before"] = float(np.median(r["speedup_over_before_turns"]))
        r["difference_over_time_step_error"] = r["rms_difference_to_reference"] / scale
        r["equal_accuracy"] = bool(r["difference_over_time_step_error"] < 0.1)
    result = {
        "what": "pimpleFoam linear-solver settings on the reduced rigid channel (48 x 24 x 40), "
                "from the shipped turbulent state",
        "command": f"python benchmarks/bench_solver_settings.py --duration {args.duration:g} "
                   f"--np {args.np} --repeat {args.repeat}"
                   + (f" --only {args.only}" if args.only else ""),
        "duration_time_units": args.duration, "ranks": args.np,
        "time_step_error_rms": scale,
        "accuracy_rule": "equal accuracy: rms |U - U_reference| below 0.1 of the earlier settings' "
                         "difference at half the Courant number",
        "load_average_at_end": list(__import__("os").getloadavg()),
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "settings": rows,
    }
    if args.output.exists() and "turbulent" in (old := json.loads(args.output.read_text())):
        result["turbulent"] = old["turbulent"]
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    print(f"{'setting':24s} {'ms/step':>8s} {'speed-up':>8s} {'rms dU':>10s} {'/dt err':>8s}")
    for name, r in rows.items():
        print(f"{name:24s} {r['cpu_s_per_step'] * 1e3:8.1f} {r['speedup_over_before']:8.2f} "
              f"{r['rms_difference_to_reference']:10.2e} "
              f"{r['difference_over_time_step_error']:8.3f}")
    print(f"[solver-settings] wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
