"""Fluid charts: resolution against the analytic laminar solution (and the turbulent
benchmark's point), multidirect forcing iterations, the Courant stability map, cost against the
number of cells, MPI 1 against 2 ranks."""

from __future__ import annotations

import json
import math
import re
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from coupler.foam.case import write_case
from coupler.foam.fields import read_internal_field, read_scalar_entry
from coupler.foam.records import read_ibm_forces
from coupler.foam.run import FoamError, prepare_mesh, run_case
from coupler.foam.times import time_directories

from ..scene import Scene, scene_from_dict
from . import charts
from .analysis import fit_power_law, run_outcome

__all__ = ["cell_scaling", "courant_map", "mpi_ranks", "multidirect", "resolution"]

Say = Callable[[str], None]
RE = 20.0  # the laminar IBM plate of tests/openfoam_case/test_ibm_plate.py
H_P = 0.125
LZ = 1.125
_RE_EXEC = re.compile(r"^ExecutionTime = (\S+) s", re.MULTILINE)


def plate_scene(n: int, iterations: int = 16, end_time: float = 30.0, max_courant: float = 0.9,
                max_dt: float = 0.05, reynolds: float = RE, initial: str = "laminar") -> Scene:
    """The laminar IBM plate channel (tests/openfoam_case/test_ibm_plate.py) at ``n`` cells per channel
    height, 4 cells long and 1 wide (the flow is x- and y-invariant)."""
    if round(H_P * n) != H_P * n:
        raise ValueError(f"n = {n}: the plate height {H_P} must be a whole number of cells")
    return scene_from_dict({
        "scene": {"name": f"bench-ibm-plate-{n}"},
        "domain": {"lx": 4 / n, "ly": 1 / n, "lz": LZ, "nx": 4, "ny": 1, "nz": round(LZ * n)},
        "flow": {"reynolds_bulk": reynolds, "initial": initial},
        "time": {"end_time": end_time, "max_courant": max_courant, "max_dt": max_dt,
                 "write_interval": end_time},
        "plate": {"enabled": True, "height": H_P, "iterations": iterations},
    })


def timed_run(scene: Scene, case: Path, nranks: int = 1,
              controls: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write and run a fluid case; wall time of pimpleFoam alone (the mesh is made first).

    ``controls`` are system/controlDict entries set by hand after the case is written (e.g. a
    maxCo above the scene schema's limit of 1).
    """
    shutil.rmtree(case, ignore_errors=True)
    write_case(scene, case, nranks=nranks)
    if controls:
        from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

        control = ParsedParameterFile(str(case / "system" / "controlDict"))
        for key, value in controls.items():
            control[key] = value
        control.writeFile()
    prepare_mesh(case)
    stamps: list[float] = []  # wall clock at each time step (start-up excluded)
    t0 = time.perf_counter()
    progress = run_case(case, nranks=nranks, stream=None,
                        check=lambda _: stamps.append(time.perf_counter()) and None)
    wall = time.perf_counter() - t0
    step_wall = (stamps[-1] - stamps[0]) / (len(stamps) - 1) if len(stamps) > 2 else math.nan
    # the median step: robust to the other jobs on the shared cores
    step_median = float(np.median(np.diff(stamps))) if len(stamps) > 2 else math.nan
    simulated = float(scene["time"]["end_time"])
    log = (case / "log.pimpleFoam").read_text(errors="replace")
    cpu = [float(v) for v in _RE_EXEC.findall(log)]
    per_step = (cpu[-1] - cpu[0]) / (len(cpu) - 1) if len(cpu) > 2 else math.nan
    return {"wall_s": wall, "ranks": nranks, "steps": progress.steps,
            "cost": wall * nranks / simulated,  # core-s per T0
            "cpu_s_per_step": per_step, "wall_s_per_step": step_wall,
            "wall_s_per_step_median": step_median}


def _final(case: Path, scene: Scene) -> tuple[np.ndarray, float, np.ndarray]:
    last = time_directories(case)[-1][1]
    u = read_internal_field(last / "U", scene.ncells)
    g = read_scalar_entry(last / "uniform" / "momentumSourceProperties", "gradient")
    forces = read_ibm_forces(case)
    return u, g, forces


def plate_errors(case: Path, scene: Scene) -> dict[str, float]:
    """Profile error against the parabola on the fitted effective wall (of u_c), the wall's
    shift from the top marker layer (dx), the no-slip residual (U_b) and the momentum balance
    (IBM force + wall shear against the driving force), as tests/openfoam_case/test_ibm_plate.py."""
    u, g, forces = _final(case, scene)
    d = scene["domain"]
    dx, nu, area = scene.cell_size, scene.nu, d["lx"] * d["ly"]
    ux = u[:, 0].reshape(d["nz"], d["ny"] * d["nx"]).mean(axis=1)
    z = (np.arange(d["nz"]) + 0.5) * dx
    sel = z >= H_P + dx
    a = g / (2 * nu) * (LZ - z[sel])
    z_w = float(np.sum(a * (a * z[sel] - ux[sel])) / np.sum(a * a))
    exact = g / (2 * nu) * (z - z_w) * (LZ - z)
    u_c = g / (2 * nu) * ((LZ - z_w) / 2) ** 2
    profile = float(np.max(np.abs(ux[sel] - exact[sel])) / u_c)
    top = nu * ux[-1] / (dx / 2) * area
    bottom = nu * ux[0] / (dx / 2) * area
    driving = g * area * (LZ - H_P)
    balance = float((forces[-1, 1] + top + bottom - driving) / driving)
    return {"profile_error": profile, "wall_shift_dx": (z_w - (H_P - dx / 2)) / dx,
            "residual": float(forces[-1, 4]), "momentum_imbalance": balance,
            "pressure_gradient": float(g)}


def resolution(out: Path, quick: bool, say: Say, work: Path,
               channel_record: Path | None = None) -> dict[str, Any]:
    """Cells per channel height against the analytic laminar profile; with ``channel_record``
    (``benchmarks/bench_channel.py``'s JSON) the turbulent rigid channel against the DNS as
    one point beside them (not rerun)."""
    ns = (16, 32, 64) if quick else (16, 24, 32, 48, 64, 96)
    points = []
    for n in ns:
        scene = plate_scene(n)
        run = timed_run(scene, work / f"resolution_{n}")
        err = plate_errors(work / f"resolution_{n}", scene)
        points.append({"cells_per_height": n, "series": "laminar IBM plate, Re 20",
                       "error": err["profile_error"], "label": f"{n}", **run, **err})
        say(f"resolution: {n} cells per height: profile error {err['profile_error']:.2e} of "
            f"u_c, {run['cost']:.3g} core-s per T0")
    turbulent = _turbulent_point(channel_record) if channel_record is not None else None
    fig, axes = charts.figure(2)
    front = charts.pareto_chart(axes[0], points, "series", "label",
                                "cost [core-s per T0 = h_c/U_b]",
                                "max |u - u_exact| / u_c above the plate",
                                "fluid resolution (labels: cells per channel height)\n"
                                "laminar IBM channel, Re 20, against the parabola")
    if turbulent:
        ax = axes[1]
        ax.scatter([turbulent["cost"]], [turbulent["error"]], marker="s", color="tab:purple",
                   s=50, label="rigid channel Re_b 4500, 40 cells per h_c\n"
                   f"({channel_record.name}, not rerun)")
        ax.axhline(0.05, color="k", ls=":", lw=1, label="aim 5 %")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(turbulent["cost"] / 10, turbulent["cost"] * 10)
        ax.set_ylim(1e-2, 1.0)
        ax.set_xlabel("cost [core-s per T0 = h_c/U_b]")
        ax.set_ylabel("max |u+ - u+_MKM| / u+_MKM, z+ <= 30")
        ax.set_title("turbulent channel against the DNS of Moser, Kim & Mansour", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    charts.save(fig, out / "speed_resolution.png")
    return {"case": "laminar IBM plate channel (tests/openfoam_case/test_ibm_plate.py), 4 x 1 x 1.125 n "
            "cells, 16 multidirect iterations, t = 30 T0", "points": points,
            "pareto": [points[i]["label"] for i in front], "turbulent_reference": turbulent}


def _turbulent_point(path: Path) -> dict[str, Any]:
    """The turbulent rigid channel's cost and error from its record.

    Raises
    ------
    FileNotFoundError
        Without the record.
    """
    data = json.loads(Path(path).read_text())
    t0, t1 = data["simulated_time"]
    return {"source": str(path), "cells_per_height": data["grid"][2],
            "cells": data["cells"], "ranks": data["ranks"],
            "cost": data["wall_time_log_s"] * data["ranks"] / (t1 - t0),
            "error": data["mean_profile_with_u_tau_from_G"]["u_plus_max_rel_dev_bottom"],
            "note": "wall time of the whole log on 2 shared ranks; error: max u+ deviation "
                    "from MKM for z+ <= 30 at the bottom wall"}


def multidirect(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """Multidirect forcing iterations against the no-slip residual and the momentum balance."""
    iterations = (1, 2, 3, 4) if quick else (1, 2, 3, 4, 6, 8, 16)
    n = 32
    points = []
    for k in iterations:
        scene = plate_scene(n, iterations=k)
        run = timed_run(scene, work / f"multidirect_{k}")
        err = plate_errors(work / f"multidirect_{k}", scene)
        points.append({"iterations": k, "label": f"{k}", **run, **err,
                       "imbalance": abs(err["momentum_imbalance"])})
        say(f"multidirect: {k} iterations: residual {err['residual']:.2e} U_b, momentum "
            f"imbalance {err['momentum_imbalance']:+.2e}, {run['cost']:.3g} core-s per T0")
    fig, axes = charts.figure(2)
    for ax, key, name in ((axes[0], "residual", "no-slip residual at the markers / U_b"),
                          (axes[1], "imbalance",
                           "|IBM force + wall shear - driving| / driving")):
        pts = [dict(p, series="laminar IBM plate, 32 cells per h_c", error=p[key])
               for p in points]
        charts.pareto_chart(ax, pts, "series", "label", "cost [core-s per T0]", name,
                            "multidirect forcing iterations N_s (labels)")
    charts.save(fig, out / "speed_multidirect.png")
    return {"case": f"laminar IBM plate, {n} cells per channel height, Re 20, t = 30 T0",
            "points": points}


def courant_map(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """[time] max_courant until the fluid stops with its instability message."""
    cos = (0.5, 2.0, 4.0, 8.0, 32.0) if quick else (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
    flows = (("laminar plate, Re 20", RE, "laminar"),
             ("eq. 4.18 start, Re 2000", 2000.0, "thesis"))
    points = []
    for name, re_b, initial in flows:
        for co in cos:
            scene = plate_scene(32, iterations=3, end_time=10.0, max_courant=min(co, 1.0),
                                max_dt=10.0, reynolds=re_b, initial=initial)
            case = work / f"courant_{initial}_{co:g}"

            def run(scene=scene, case=case, co=co) -> dict[str, Any]:
                # the scene schema stops at max_courant = 1: maxCo is set in the case
                r = timed_run(scene, case, controls={"maxCo": co})
                u, _, _ = _final(case, scene)
                return {**r, "u_max": float(np.abs(u).max())}

            def bounded(m: dict[str, Any]) -> str | None:
                if not math.isfinite(m["u_max"]) or m["u_max"] > 10.0:
                    return f"|u| reached {m['u_max']:.3g} U_b without a stop"
                return None

            o = run_outcome(run, (FoamError,), bounded)
            points.append({"max_courant": co, "flow": name, **o.as_dict()})
            say(f"courant map: {name}, max_courant {co:g}: {o.status}")
    fig, (ax,) = charts.figure(height=3.0, width=7.0)
    charts.stability_chart(ax, points, "max_courant", "flow", "[time] max_courant [-]", "",
                           "fluid time step: IBM plate channel, 32 cells per h_c, 3 "
                           "iterations, t = 10 T0")
    charts.save(fig, out / "stability_courant.png")
    return {"case": "IBM plate channel, 32 cells per h_c, max_dt 10, t = 10 T0", "points": points}


def _channel_scene(n: int, steps: int = 40) -> Scene:
    dt = 0.2 / n  # Courant 0.3 at u = 1.5: a fixed step, the same number of steps for every n
    return scene_from_dict({
        "scene": {"name": f"bench-channel-{n}"},
        "domain": {"lx": 1.0, "ly": 0.5, "lz": 1.0, "nx": n, "ny": n // 2, "nz": n},
        "flow": {"reynolds_bulk": 100.0, "initial": "laminar", "noise_amplitude": 0.1},
        "time": {"end_time": steps * dt, "max_courant": 1.0, "initial_dt": dt, "max_dt": dt,
                 "write_interval": steps * dt},
    })


def cell_scaling(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """CPU per fluid step against the number of cells (rigid channel, one rank)."""
    ns = (8, 16, 24, 32) if quick else (8, 16, 24, 32, 48, 64)
    rows = []
    for n in ns:
        scene = _channel_scene(n)
        run = timed_run(scene, work / f"cells_{n}")
        per_step = run["wall_s_per_step_median"]
        rows.append({"cells": scene.ncells, "seconds_per_step": per_step,
                     "cpu_s_per_step": run["cpu_s_per_step"],
                     "core_us_per_cell_step": 1e6 * per_step / scene.ncells})
        say(f"cell scaling: {scene.ncells} cells: {per_step * 1e3:.3g} ms per step")
    p, a = fit_power_law([r["cells"] for r in rows], [r["seconds_per_step"] for r in rows])
    return {"case": "rigid channel 1 x 0.5 x 1, Re 100, parabola + 10 % noise, 40 fixed steps; the "
            "median wall time of a step (start-up excluded, robust to the other jobs)", "rows": rows,
            "exponent": p, "prefactor": a}


def mpi_ranks(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """The same fluid case on 1 and 2 MPI ranks."""
    n = 32 if quick else 48
    rows = []
    for ranks in (1, 2):
        scene = _channel_scene(n)
        run = timed_run(scene, work / f"mpi_{ranks}", nranks=ranks)
        per_step = run["wall_s_per_step_median"]
        rows.append({"ranks": ranks, "cells": scene.ncells, "wall_s": run["wall_s"],
                     "wall_s_per_step": per_step,
                     "core_us_per_cell_step": 1e6 * per_step * ranks / scene.ncells})
        say(f"MPI: {ranks} rank(s), {scene.ncells} cells: {per_step * 1e3:.3g} ms per step "
            f"(wall, start-up excluded; {run['wall_s']:.2f} s in all)")
    return {"case": f"rigid channel {n} x {n // 2} x {n}, 40 fixed steps; median wall time of "
            "a step (start-up, decomposePar, reconstructPar excluded; 'wall_s' includes them)", "rows": rows,
            "speedup": rows[0]["wall_s_per_step"] / rows[1]["wall_s_per_step"],
            "note": "2 cores shared with other jobs: the 2-rank run competes with them",
            "speedup_with_startup": rows[0]["wall_s"] / rows[1]["wall_s"]}
