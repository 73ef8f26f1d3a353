"""Cost of a coupled fluid step against a bare one, side by side: ``benchmarks/results/cost.json``.

On the reduced erosion box (``workflows/scenes/channel_erosion_reduced.toml``, 48 x 24 x 45,
from the shipped state ``workflows/states/channel_re4500_reduced.npz``) and, with
``--thesis``, on the thesis's resolution and lattice in the box 1.25 x 0.625 x 1.125 (120 x 60
x 108 cells, about 20 min on 2 cores), in ``--rounds`` rounds of: bare pimpleFoam (plate
disabled, same mesh), the option with a rigid plate from a file, the coupled spin-up (markers
at rest), the serial-explicit and the parallel-explicit coupled runs. Each run takes a fixed
step of 0.0075 T0, discards ``--discard`` steps and times ``--timed``; wall clocks, not the
log's ClockTime (what each clock is: :mod:`coupler.bench.cost`).

Keys of ``cost.json``:

- ``command``, ``date``, ``machine`` (``cores``, ``load_average_1min_start``/``_end``:
  the machine is shared; compare ratios measured in the same run);
- ``meshes.<reduced|thesis>``: ``cells``, ``ranks``, ``time_step`` [T0],
  ``steps_discarded``, ``steps_timed``, ``rounds``, ``load_average_1min`` (before the first
  round and after each), ``configurations``;
- ``mpi_speedup`` (with ``--mpi``): ``cells``, ``one_rank`` and ``two_ranks`` (each as a mesh
  above, bare and serial only) and ``speedup.<bare|serial>``: wall s per step on 1 rank over
  that on 2 (the serial one is the coupled fluid's, its window included); a record carried
  over from an earlier run (a mesh, or the speed-up, that this run did not measure: see
  ``--thesis-only``) names that run in ``measured_by``;
- ``configurations.<bare|option_file|at_rest|serial|parallel>``:
  ``core_us_per_cell_step`` (fluid ranks x wall s / (cells x steps), median over the rounds),
  ``ratio_to_bare`` (within each round, then the median), ``wall_s_per_step``,
  ``cpu_s_per_step_master`` (the log's ExecutionTime: the master's CPU time, without the time
  it sleeps waiting), ``clock`` (which wall clock), ``rounds`` (each round's numbers:
  ``option_s_per_step`` the option's parts per step; for coupled runs
  ``fluid_master_s_per_window`` and ``coupler_s_per_window``);
- coupled configurations also ``window_split_s`` [s per window, median over rounds]:
  ``fluid_solver`` (the rest of the fluid's steps), ``option_forcing`` (stencils, multidirect
  iterations, source), ``option_predictor``, ``exchange`` (the fluid's send and receive and the
  scatter to its ranks, without waiting), ``waiting`` (the fluid's master waiting for the
  coupler's frame), ``solid`` and ``coupler`` (the coupler's history: the solid's part, and the
  coupler's own work with its side of the exchange), ``window_wall`` (the fluid's window).

Usage::

    python benchmarks/bench_cost.py [--np 2] [--discard 20] [--timed 30] [--rounds 2]
        [--thesis [--thesis-rounds 1] | --thesis-only] [--mpi | --mpi-only] [--work runs/bench_cost] [--output benchmarks/results/cost.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from coupler.bench.cost import CONFIGURATIONS, measure

ROOT = Path(__file__).resolve().parent.parent


def table(result: dict) -> str:
    """The Markdown table of docs/results.md: per mesh and configuration."""
    lines = [("| mesh | configuration | core-us per cell-step | x bare | ms per step | "
              "window split [ms]: solver / forcing / predictor / exchange / waiting / solid / "
              "coupler |"), "|---|---|---|---|---|---|"]
    for mesh, m in result["meshes"].items():
        for name, c in m["configurations"].items():
            split = c.get("window_split_s")
            parts = " / ".join(f"{1e3 * split[k]:.1f}" for k in (
                "fluid_solver", "option_forcing", "option_predictor", "exchange", "waiting",
                "solid", "coupler")) if split else "-"
            lines.append(f"| {mesh} ({m['cells']} cells, {m['ranks']} ranks) | {name} | "
                         f"{c['core_us_per_cell_step']:.2f} | {c['ratio_to_bare']:.2f} | "
                         f"{1e3 * c['wall_s_per_step']:.1f} | {parts} |")
    return "\n".join(lines)


def carry_over(result: dict, earlier: Path) -> None:
    """Records this run did not measure, taken from the earlier output ``earlier``: the other
    mesh and the 2-rank speed-up, each naming the run that measured it in ``measured_by``."""
    if not earlier.exists():
        return
    old = json.loads(earlier.read_text())
    by = {"command": old.get("command"), "date": old.get("date")}
    for mesh, record in old.get("meshes", {}).items():
        if mesh not in result["meshes"]:
            result["meshes"][mesh] = {"measured_by": record.get("measured_by", by), **record}
    if "mpi_speedup" not in result and "mpi_speedup" in old:
        result["mpi_speedup"] = {"measured_by": old["mpi_speedup"].get("measured_by", by),
                                 **old["mpi_speedup"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--np", type=int, default=2, help="fluid ranks")
    parser.add_argument("--discard", type=int, default=20, help="steps left out at the start")
    parser.add_argument("--timed", type=int, default=30, help="steps timed after them")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of every configuration")
    parser.add_argument("--thesis", action="store_true",
                        help="also the thesis's resolution (777 600 cells; about 35 min a "
                             "round)")
    parser.add_argument("--thesis-rounds", type=int, default=None,
                        help="rounds on the thesis's mesh (default: --rounds)")
    parser.add_argument("--thesis-only", action="store_true",
                        help="only the thesis's mesh; the reduced box's record (and the "
                             "2-rank speed-up's without --mpi) is kept from --output")
    parser.add_argument("--mpi-only", action="store_true",
                        help="only the 2-rank speed-up (--mpi); the meshes' records are kept "
                             "from --output")
    parser.add_argument("--mpi", action="store_true",
                        help="also the 2-rank speed-up: bare and serial on the 'fine' mesh "
                        "(154 350 cells) with 1 and with 2 ranks (about 6 min)")
    parser.add_argument("--configurations", default=",".join(CONFIGURATIONS),
                        help="some of " + ", ".join(CONFIGURATIONS) + " (bare among them)")
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "bench_cost")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "results" /
                        "cost.json")
    args = parser.parse_args()
    args.work = args.work.resolve()  # the scenes name their initial states by absolute paths
    configurations = tuple(filter(None, args.configurations.split(",")))
    unknown = set(configurations) - set(CONFIGURATIONS)
    if unknown:
        parser.error(f"--configurations: unknown {sorted(unknown)}")
    wall0 = time.perf_counter()

    def say(text: str) -> None:
        s = int(time.perf_counter() - wall0)
        print(f"[cost {s // 60}:{s % 60:02d}] {text}", flush=True)

    result = {"command": "python benchmarks/bench_cost.py " + " ".join(sys.argv[1:]),
              "date": time.strftime("%Y-%m-%d %H:%M"),
              "machine": {"cores": os.cpu_count(),
                          "load_average_1min_start": os.getloadavg()[0]},
              "meshes": {}}
    args.mpi = args.mpi or args.mpi_only
    meshes = () if args.mpi_only else ("thesis",) if args.thesis_only else \
        ("reduced", "thesis") if args.thesis else ("reduced",)
    for mesh in meshes:
        rounds = args.thesis_rounds if mesh == "thesis" and args.thesis_rounds else args.rounds
        result["meshes"][mesh] = measure(mesh, args.work, say, args.np, args.discard,
                                         args.timed, rounds, configurations)
    if args.mpi:
        one, two = (measure("fine", args.work, say, ranks, args.discard, args.timed,
                            args.rounds, ("bare", "serial")) for ranks in (1, 2))
        result["mpi_speedup"] = {
            "mesh": "fine", "cells": one["cells"], "one_rank": one, "two_ranks": two,
            "speedup": {name: one["configurations"][name]["wall_s_per_step"]
                        / two["configurations"][name]["wall_s_per_step"]
                        for name in ("bare", "serial")}}
        say("2-rank speed-up on the fine mesh: " + ", ".join(
            f"{k} {v:.2f}" for k, v in result["mpi_speedup"]["speedup"].items()))
    carry_over(result, args.output)
    result["machine"]["load_average_1min_end"] = os.getloadavg()[0]
    result["wall_s"] = time.perf_counter() - wall0
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=1, default=float) + "\n")
    print(table(result))
    say(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
