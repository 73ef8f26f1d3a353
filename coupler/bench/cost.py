"""What a coupled fluid step costs against a bare one, side by side in one run.

On one mesh, in rounds (each round runs every configuration once, so that the machine's noise
hits them alike):

- ``bare``: pimpleFoam alone (the plate disabled, the same mesh, the shipped turbulent state
  resampled onto the whole box);
- ``option_file``: pimpleFoam + the immersed-boundary option with a rigid plate's markers
  from a file (no coupler);
- ``at_rest``: the coupled run's spin-up: markers at rest from the coupler every window, the
  solid process idle;
- ``serial``, ``parallel``: the coupled run with the serial-explicit and the parallel-explicit
  scheme from the first window.

Every run takes the same fixed time step (``DT``, the reduced scene's usual step; the
Courant limit of the scene still holds), discards its first ``discard`` steps and times the
next ``timed``. The wall time of a step is measured by wall clocks, never by the solver log's
``ClockTime`` (whole seconds): the option's own clock (``clock_s`` of its force record, master
rank) where the option runs, the times at which this process reads each ``Time =`` line of
the solver's output for ``bare`` (both for ``option_file``, as a cross-check). The log's
``ExecutionTime`` (the master's CPU time, which leaves out the time it sleeps waiting for
the coupler) is kept beside it. Cost: core-microseconds per cell and step, fluid ranks x wall
seconds / (cells x steps); the ratio to ``bare`` is taken within a round, then the median
over the rounds (every other round runs the configurations in reverse order).

The coupled configurations split a window (mean over the timed windows, seconds per window):
``fluid_master`` from the option's timers (the parts add up to the fluid's window: the
solver's own work, the option's predictor and forcing, the exchange, waiting for the coupler,
the scatter of the markers) and ``coupler`` from the coupler's history (``windows/timing``:
fluid, solid, exchange, coupler; the window as the coupler sees it). In the serial scheme
the fluid's waiting is the solid's and the coupler's time; the parallel scheme overlaps the
solid with the fluid.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import statistics
import time
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from coupler.foam.records import IBM_TIMING_COLUMNS, read_ibm_timings
from coupler.foam.run import project_root, run_case
from coupler.scene import scene_from_dict

__all__ = ["CONFIGURATIONS", "DT", "cost", "measure", "mesh_raw"]

Say = Callable[[str], None]
CONFIGURATIONS = ("bare", "option_file", "at_rest", "serial", "parallel")
DT = 0.0075  # T0: the reduced erosion run's mean step (benchmarks/results/erosion_reduced.json)
_EXEC = re.compile(r"^ExecutionTime = ([0-9.eE+-]+) s", re.MULTILINE)
_COL = {name: k + 1 for k, name in enumerate(IBM_TIMING_COLUMNS)}  # time is column 0


def _scene_path() -> Path:
    # the reduced scene with c read in SI, the damping these costs were measured with
    return project_root() / "workflows" / "scenes" / "channel_erosion_reduced_si.toml"


_MATCHING_BOX = {"lx": 1.2, "ly": 0.6, "nx": 48, "ny": 24}


def _state_path() -> Path:
    return project_root() / "workflows" / "states" / "channel_re4500_reduced.npz"


def mesh_raw(mesh: str, work: Path) -> dict[str, Any]:
    """The scene of a mesh, its initial state resampled when the mesh is not the shipped one.

    ``reduced``: ``channel_erosion_reduced_si.toml`` on the fluid's lattice in the rigid channel's
    box, as it was when these costs were first measured (48 x 24 x 45, 5 + 2 layers, G0 =
    3.17e-3 J/m^2, 2-step windows, no ramp; the scene now has the thesis's lattice).
    ``fine``: 56 cells per channel height in the box 1.25 x 0.625 x 1.125 (70 x 35 x 63 = 154 350 cells, the plate 7
    cells on the matching lattice), the mesh of the 2-rank speed-up. ``thesis``: the
    thesis's resolution and lattice (dx = 1/96, 12 particle layers under 0.125, its fracture
    energy 1.32e-3 J/m^2) in the box 1.25 x 0.625 x 1.125 (120 x 60 x 108 = 777 600 cells,
    whole numbers of cells along x and y).
    """
    raw = tomllib.loads(_scene_path().read_text())
    # the scene as these costs were first measured (until 2026-12-18): the fluid's lattice,
    # its scaled G0, 2-step windows, no ramp, in the rigid channel's box and from its state
    raw["domain"].update(_MATCHING_BOX)
    raw["plate"].pop("solid_layers", None)
    raw["solid"]["fracture_energy"] = 3.17e-3
    raw["coupling"].update(window_steps=2, spinup_windows=250, load_ramp_windows=0)
    raw["flow"]["initial_state"] = str(_state_path())
    if mesh == "thesis":
        raw["scene"]["name"] = "channel-erosion-thesis-resolution"
        raw["domain"].update(lx=1.25, ly=0.625, nx=120, ny=60, nz=108)
        raw["plate"]["solid_layers"] = 12
        raw["solid"]["fracture_energy"] = 1.32e-3
    elif mesh == "fine":
        raw["scene"]["name"] = "channel-erosion-56-cells"
        raw["domain"].update(lx=1.25, ly=0.625, nx=70, ny=35, nz=63)
    elif mesh != "reduced":
        raise ValueError(f"mesh {mesh!r}: expected reduced, fine or thesis")
    if mesh != "reduced":
        from coupler.foam.flow_state import resample_state

        d, height = raw["domain"], raw["plate"]["height"]
        state = work / f"initial_{mesh}.npz"
        if not state.exists():
            resample_state(_state_path(), state, d["nx"], d["ny"],
                           d["nz"] - round(height * d["nx"] / d["lx"]), d["lx"], d["ly"],
                           d["lz"] - height)
        raw["flow"]["initial_state"] = str(state)
    return raw


def _configured(base: dict[str, Any], name: str, steps: int, work: Path) -> dict[str, Any]:
    """The scene of one configuration, for ``steps`` steps of DT."""
    raw = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    raw["scene"]["name"] = f"{raw['scene']['name']}-cost-{name}"
    end = (steps + 10) * DT  # the coupled runs stop by their window count first
    raw["time"].update(end_time=end, initial_dt=DT, max_dt=DT, write_interval=end)
    raw["coupling"].update(checkpoint_every=10**6)
    if name in ("bare", "option_file"):
        raw["coupling"]["enabled"] = False
        raw["plate"]["markers"] = "file"
    if name == "bare":
        from coupler.foam.flow_state import resample_state

        raw["plate"]["enabled"] = False
        d = raw["domain"]
        state = work / f"initial_bare_{d['nx']}x{d['ny']}x{d['nz']}.npz"
        if not state.exists():  # the turbulent state over the whole box: no plate
            resample_state(Path(base["flow"]["initial_state"]), state, d["nx"], d["ny"],
                           d["nz"], d["lx"], d["ly"], d["lz"])
        raw["flow"]["initial_state"] = str(state)
    elif name == "at_rest":
        raw["coupling"].update(spinup_windows=10**6, scheme="serial-explicit")
    elif name in ("serial", "parallel"):
        raw["coupling"].update(spinup_windows=0, scheme=f"{name}-explicit")
    return raw


def _cpu_per_step(log: Path, first: int, steps: int) -> float:
    """The master's CPU seconds per step over steps first .. first + steps - 1 (the log's
    ExecutionTime after each step)."""
    cpu = [float(v) for v in _EXEC.findall(log.read_text(errors="replace"))]
    if len(cpu) < first + steps or first < 1:
        return math.nan
    return (cpu[first + steps - 1] - cpu[first - 1]) / steps


def _option_split(rows: np.ndarray, first: int, steps: int) -> dict[str, float]:
    """Mean wall seconds per step of the option's parts over rows first .. first + steps - 1,
    and the step's wall time from the clock of the row after each."""
    sel = slice(first, first + steps)
    mean = {name[:-2]: float(rows[sel, col].mean()) for name, col in _COL.items()
            if name != "clock_s"}
    step = float((rows[first + steps, _COL["clock_s"]] - rows[first, _COL["clock_s"]]) / steps)
    forcing = mean["stencil"] + mean["iterations"] + mean["source"]
    return {"step": step, "predictor": mean["predictor"], "forcing": forcing,
            "stencil": mean["stencil"], "iterations": mean["iterations"],
            "source": mean["source"], "exchange": mean["exchange"] - mean["wait"],
            "waiting": mean["wait"], "scatter": mean["scatter"],
            "solver": step - mean["predictor"] - forcing - mean["exchange"] - mean["scatter"]}


def _coupler_split(case: Path, rows: np.ndarray, first: int, steps: int) -> dict[str, Any]:
    """The coupler's history ``timing`` (s per window) over the windows of the timed steps."""
    import h5py

    from coupler.coupling.history import TIMING
    from coupler.foam.times import time_slack

    lo, hi = rows[first - 1, 0], rows[first + steps - 1, 0]
    with h5py.File(case / "history.h5", "r") as h:
        t, timing = h["windows/time"][:], h["windows/timing"][:]
    sel = (t > lo + time_slack(lo)) & (t <= hi + time_slack(hi))
    out = {name: float(timing[sel, getattr(TIMING, name)].mean()) for name in TIMING._fields}
    out["windows"] = int(sel.sum())
    out["total"] = float(timing[sel].sum(axis=1).mean())
    return out


def _run(base: dict[str, Any], name: str, case: Path, ranks: int, discard: int, timed: int,
         work: Path) -> dict[str, Any]:
    """One configuration once: its wall time per step, CPU per step and, with the option,
    its split."""
    from coupler.foam.case import write_case

    raw = _configured(base, name, discard + timed + 1, work)
    scene = scene_from_dict(raw, source=_scene_path())
    shutil.rmtree(case, ignore_errors=True)
    write_case(scene, case, nranks=ranks)
    stamps: list[float] = []
    window = int(raw["coupling"]["window_steps"])
    t0 = time.perf_counter()
    if name in ("bare", "option_file"):
        run_case(case, nranks=ranks, stream=None,
                 check=lambda _: stamps.append(time.perf_counter()) and None)
    else:
        from coupler.coupling import CoupledRun

        CoupledRun(case, nranks=ranks, stream=None).run(
            max_windows=math.ceil((discard + timed + 1) / window) + 1)
    out: dict[str, Any] = {"ranks": ranks, "cells": scene.ncells,
                           "wall_s_in_all": time.perf_counter() - t0,
                           "cpu_s_per_step_master": _cpu_per_step(case / "log.pimpleFoam",
                                                                  discard, timed)}
    if stamps:
        if len(stamps) < discard + timed + 1:
            raise RuntimeError(f"{name}: only {len(stamps)} steps in {case}")
        out["wall_s_per_step_log_lines"] = (stamps[discard + timed] - stamps[discard]) / timed
        out["wall_s_per_step"] = out["wall_s_per_step_log_lines"]
        out["clock"] = "this process's clock at each 'Time =' line of the solver's output"
    if name != "bare":
        rows = read_ibm_timings(case)
        if len(rows) < discard + timed + 1:
            raise RuntimeError(f"{name}: only {len(rows)} steps recorded in {case}")
        split = _option_split(rows, discard, timed)
        out["wall_s_per_step"] = split["step"]
        out["clock"] = "the option's clock_s (master rank, steady clock)"
        out["option_s_per_step"] = split
        if name not in ("bare", "option_file"):
            out["window_steps"] = window
            out["fluid_master_s_per_window"] = {k: v * window for k, v in split.items()}
            out["coupler_s_per_window"] = _coupler_split(case, rows, discard, timed)
    out["core_us_per_cell_step"] = 1e6 * ranks * out["wall_s_per_step"] / scene.ncells
    out["load_average_after"] = os.getloadavg()[0]
    return out


def _window_split(runs: list[dict[str, Any]]) -> dict[str, float]:
    """The issue's split of a coupled window [s], medians over the rounds: the option's
    forcing and predictor, the fluid's exchange (with the scatter), its waiting, the solid,
    the coupler (its own work and its side of the exchange), and the solver's own work."""
    def med(get) -> float:
        return float(statistics.median(get(r) for r in runs))

    return {"fluid_solver": med(lambda r: r["fluid_master_s_per_window"]["solver"]),
            "option_forcing": med(lambda r: r["fluid_master_s_per_window"]["forcing"]),
            "option_predictor": med(lambda r: r["fluid_master_s_per_window"]["predictor"]),
            "exchange": med(lambda r: r["fluid_master_s_per_window"]["exchange"]
                            + r["fluid_master_s_per_window"]["scatter"]),
            "waiting": med(lambda r: r["fluid_master_s_per_window"]["waiting"]),
            "solid": med(lambda r: r["coupler_s_per_window"]["solid"]),
            "coupler": med(lambda r: r["coupler_s_per_window"]["coupler"]
                           + r["coupler_s_per_window"]["exchange"]),
            "window_wall": med(lambda r: r["fluid_master_s_per_window"]["step"])}


def measure(mesh: str, work: Path, say: Say, ranks: int = 2, discard: int = 20,
            timed: int = 30, rounds: int = 2,
            configurations: tuple[str, ...] = CONFIGURATIONS) -> dict[str, Any]:
    """Every configuration on ``mesh`` in ``rounds`` rounds; per configuration the median
    cost and ratio to bare, each round's, and the coupled window's split."""
    if "bare" not in configurations:
        raise ValueError("the configurations must include bare (the ratios are to it)")
    work.mkdir(parents=True, exist_ok=True)
    base = mesh_raw(mesh, work)
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in configurations}
    load = [os.getloadavg()[0]]
    for r in range(rounds):
        # every other round in reverse order: a load that drifts over the run hits both ends
        for name in configurations if r % 2 == 0 else configurations[::-1]:
            run = _run(base, name, work / f"{mesh}_{name}", ranks, discard, timed, work)
            shutil.rmtree(work / f"{mesh}_{name}", ignore_errors=True)
            runs[name].append(run)
            say(f"cost {mesh}, round {r + 1}/{rounds}: {name}: "
                f"{run['wall_s_per_step'] * 1e3:.1f} ms per step, "
                f"{run['core_us_per_cell_step']:.2f} core-us per cell-step "
                f"(load average {run['load_average_after']:.2f})")
        bare = runs["bare"][r]["core_us_per_cell_step"]
        for name in configurations:
            runs[name][r]["ratio_to_bare"] = runs[name][r]["core_us_per_cell_step"] / bare
        say(f"cost {mesh}, round {r + 1}/{rounds}: x bare: " + ", ".join(
            f"{name} {runs[name][r]['ratio_to_bare']:.2f}" for name in configurations))
        load.append(os.getloadavg()[0])
    configs = {}
    for name, rs in runs.items():
        configs[name] = {
            "core_us_per_cell_step": statistics.median(r["core_us_per_cell_step"] for r in rs),
            "ratio_to_bare": statistics.median(r["ratio_to_bare"] for r in rs),
            "wall_s_per_step": statistics.median(r["wall_s_per_step"] for r in rs),
            "cpu_s_per_step_master": statistics.median(r["cpu_s_per_step_master"] for r in rs),
            "clock": rs[0]["clock"], "rounds": rs}
        if "fluid_master_s_per_window" in rs[0]:
            configs[name]["window_split_s"] = _window_split(rs)
    return {"mesh": mesh, "cells": runs["bare"][0]["cells"], "ranks": ranks,
            "time_step": DT, "steps_discarded": discard, "steps_timed": timed,
            "rounds": rounds, "load_average_1min": load, "configurations": configs}


def cost(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """``erosim bench`` part: the reduced box, 2 ranks (quick: 10 discarded, 16 timed steps,
    one round; else 20 and 30, two rounds)."""
    if quick:
        return measure("reduced", work, say, discard=10, timed=16, rounds=1)
    return measure("reduced", work, say)
