"""Timed run of the thesis scene at full size: a few coupled windows, core-seconds per step.

The scene ``workflows/scenes/thesis.toml`` (288 x 144 x 108 = 4.48e6 fluid cells, 288 x 144 x 14
particles) with the fluid on ``--np`` ranks, coupled from the first window (no spin-up), for
``--windows`` windows of ``--steps`` fluid steps. Writes ``benchmarks/results/thesis_scale.json``:
the fluid's CPU seconds per step (from its log) over the warm steps, those after the first
``--discard`` (the first pressure solves from the undeveloped initial field are not the steady
cost), the coupler's wall-time split over the same windows, and the projection to the thesis's
45500 steps against its 31000 core-hours. The cold figure (every step after the first) is kept
beside it.

Usage::

    python benchmarks/bench_thesis_scale.py [--np 2] [--windows 25] [--steps 2] [--discard 20]
"""

from __future__ import annotations

import argparse
import json
import re
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np

from coupler.coupling import CoupledRun
from coupler.coupling.history import TIMING
from coupler.foam.case import write_case
from coupler.scene import scene_from_dict

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--np", type=int, default=2)
    parser.add_argument("--windows", type=int, default=25)
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--discard", type=int, default=20, help="first fluid steps not timed")
    parser.add_argument("--run-dir", default=str(ROOT / "runs" / "thesis_scale"))
    args = parser.parse_args()
    raw = tomllib.loads((ROOT / "workflows/scenes/thesis.toml").read_text())
    raw["coupling"].update(spinup_windows=0, window_steps=args.steps,
                           checkpoint_every=10_000)
    raw["parallel"]["ranks"] = args.np
    scene = scene_from_dict(raw, source=ROOT / "workflows/scenes/thesis.toml")
    case = Path(args.run_dir)
    t0 = time.perf_counter()
    write_case(scene, case, nranks=args.np)
    t_case = time.perf_counter() - t0
    t0 = time.perf_counter()
    summary = CoupledRun(case, nranks=args.np).run(max_windows=args.windows)
    t_run = time.perf_counter() - t0
    log = (case / "log.pimpleFoam").read_text()
    cpu = [float(x) for x in re.findall(r"^ExecutionTime = ([0-9.eE+-]+) s", log, re.MULTILINE)]
    steps = len(cpu)
    cold = (cpu[-1] - cpu[0]) / (steps - 1) if steps > 1 else float("nan")
    warm = steps - 1 - args.discard
    per_step = (cpu[-1] - cpu[args.discard]) / warm if warm >= 2 else float("nan")
    core_s = per_step * args.np
    with h5py.File(case / "history.h5") as h:
        timing = h["windows/timing"][:][-(warm // args.steps):].sum(axis=0) if warm >= 2 \
            else h["windows/timing"][:].sum(axis=0)
    result = {
        "scene": "workflows/scenes/thesis.toml",
        "cells": scene.ncells,
        "particles": (288 * 144 * 14),
        "ranks": args.np,
        "windows": summary.windows,
        "fluid_steps": steps,
        "warm_steps_timed": warm,
        "fluid_cpu_s_per_step_per_rank": per_step,
        "cold_fluid_cpu_s_per_step_per_rank": cold,
        "core_s_per_step": core_s,
        "wall_time_split_s_warm_windows": dict(zip(TIMING._fields, timing.tolist(), strict=True)),
        "case_writing_s": t_case,
        "run_s_including_start_up": t_run,
        "projected_core_hours_for_45500_steps": core_s * 45500 / 3600,
        "thesis_core_hours": 31000,
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    out = ROOT / "benchmarks" / "results" / "thesis_scale.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0 if np.isfinite(core_s) else 1


if __name__ == "__main__":
    raise SystemExit(main())
