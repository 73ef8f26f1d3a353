"""A coupler killed at random moments restarts from its last checkpoint and continues the same run.

The turbulent reduced erosion scene with c in SI (``channel_erosion_reduced_si.toml``: bulk Re
4500 from its shipped state, the thesis's plate of 100 800 particles, the fluid on 2 ranks)
with 2 spin-up windows, a 2-window load ramp and checkpoints every 4 windows. One uninterrupted run of
:data:`REFERENCE_WINDOWS` windows is the reference. Each trial writes the case anew, starts the
coupler, SIGKILLs it at a random moment 0-1.5 s after its window-8 checkpoint appears (it is
then in windows 8-12: inside the history's writes, the fluid's and the solid's windows, or the
next checkpoint's files), kills what is left of its solvers, restarts with
``CoupledRun(..., restart=True)`` for 3 windows and compares those windows' history rows (forces,
times, loads, displacements, damage) with the reference's. "same run": equal to the last bit;
"different run": restarted, but some row differs (the largest relative difference is kept);
"wrong continuation": the history does not continue from the checkpoint; "failed": the
restart raised. Seeded; bounded by ``--trials``; loopback only. Writes
``benchmarks/results/kill_restart.json``.

    python benchmarks/bench_kill_restart.py [--trials 30] [--seed 1] [--ranks 2] [--work DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from coupler.coupling import CoupledRun
from coupler.foam.case import write_case
from coupler.scene import Scene, load_scene

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "channel_erosion_reduced_si.toml"  # as recorded
REFERENCE_WINDOWS = 16
"""The reference's length: the latest restart (from window 12) plus its 3 windows fit in it."""
RESTART_WINDOWS = 3
COMPARED = ("windows/force", "windows/time", "windows/solid_load_n", "surface_loads",
            "surface_displacement", "damage")


def bench_scene() -> Scene:
    scene = load_scene(SCENE)
    scene["coupling"].update(spinup_windows=2, load_ramp_windows=2, checkpoint_every=4)
    return scene


def rows(case: Path, start: int, stop: int) -> dict[str, np.ndarray]:
    """The history's rows ``start``..``stop - 1`` of the compared records."""
    with h5py.File(case / "history.h5") as h:
        index = h["windows/index"][:]
        for name in ("damage", "surface_loads", "surface_displacement"):
            h[name][:]  # every row readable
        return {"index": index, **{name: h[name][start:stop] for name in COMPARED}}


def largest_difference(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
    """The largest difference of the compared records, relative to each record's largest value."""
    worst = 0.0
    for name in COMPARED:
        scale = max(np.abs(a[name]).max(), 1e-300)
        if a[name].shape != b[name].shape:
            return float("inf")
        worst = max(worst, float(np.abs(a[name] - b[name]).max() / scale))
    return worst


def trial(case: Path, delay: float, ranks: int, reference: dict[str, np.ndarray]) -> dict:
    shutil.rmtree(case, ignore_errors=True)
    write_case(bench_scene(), case, nranks=ranks)
    code = ("import sys; from coupler.coupling import CoupledRun; "
            "CoupledRun(sys.argv[1], nranks=int(sys.argv[2]), stream=None).run()")
    coupler = subprocess.Popen([sys.executable, "-c", code, str(case), str(ranks)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    target = case / "checkpoints" / "coupler_8.json"
    deadline = time.monotonic() + 300
    while not target.exists() and time.monotonic() < deadline and coupler.poll() is None:
        time.sleep(0.01)
    time.sleep(delay)
    if coupler.poll() is not None:
        return {"delay_s": delay, "outcome": "failed",
                "error": f"the coupler ended (exit {coupler.returncode}) before its kill"}
    os.kill(coupler.pid, signal.SIGKILL)
    coupler.wait()
    subprocess.run(["pkill", "-9", "-f", str(case)], check=False)  # its solvers
    time.sleep(0.5)
    try:
        run = CoupledRun(case, nranks=ranks, stream=None, restart=True)
        summary = run.run(max_windows=RESTART_WINDOWS)
        w = run.restart_window
        assert w is not None
        got = rows(case, w, w + RESTART_WINDOWS)
        continued = summary.windows == RESTART_WINDOWS and \
            got["index"].tolist() == list(range(w + RESTART_WINDOWS))
        if not continued:
            return {"delay_s": delay, "outcome": "wrong continuation", "checkpoint": w}
        want = {name: reference[name][w:w + RESTART_WINDOWS] for name in COMPARED}
        same = all(np.array_equal(got[name], want[name]) for name in COMPARED)
        result = {"delay_s": delay, "outcome": "same run" if same else "different run",
                  "checkpoint": w}
        if not same:
            result["largest_difference"] = largest_difference(got, want)
        return result
    except Exception as exc:  # noqa: BLE001 - every failure is a result here
        return {"delay_s": delay, "outcome": "failed", "error": f"{type(exc).__name__}: {exc}"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--ranks", type=int, default=2, help="the fluid's MPI ranks (default 2)")
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "kill_restart")
    parser.add_argument("-o", "--output", type=Path,
                        default=ROOT / "benchmarks" / "results" / "kill_restart.json")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    t0 = time.perf_counter()
    reference_case = args.work / "reference"
    shutil.rmtree(reference_case, ignore_errors=True)
    write_case(bench_scene(), reference_case, nranks=args.ranks)
    CoupledRun(reference_case, nranks=args.ranks, stream=None).run(max_windows=REFERENCE_WINDOWS)
    reference = rows(reference_case, 0, REFERENCE_WINDOWS)
    print(f"[kill-restart] reference: {REFERENCE_WINDOWS} windows in "
          f"{time.perf_counter() - t0:.0f} s", flush=True)
    results = []
    for k in range(args.trials):
        results.append(trial(args.work / str(k), rng.uniform(0.0, 1.5), args.ranks, reference))
        r = results[-1]
        print(f"[kill-restart] trial {k}: {r['outcome']} (killed {r['delay_s']:.2f} s after "
              f"checkpoint 8; restarted from {r.get('checkpoint')})", flush=True)
        shutil.rmtree(args.work / str(k), ignore_errors=True)
    counts: dict[str, int] = {}
    for r in results:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    out = {"command": f"python benchmarks/bench_kill_restart.py --trials {args.trials} "
                      f"--seed {args.seed} --ranks {args.ranks}",
           "scene": "channel_erosion_reduced_si.toml, spinup_windows 2, load_ramp_windows 2, "
                    "checkpoint_every 4",
           "compared": list(COMPARED), "restart_windows": RESTART_WINDOWS,
           "trials": args.trials, "outcomes": counts, "wall_s": time.perf_counter() - t0,
           "results": results}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=1) + "\n")
    print(f"[kill-restart] {counts} in {out['wall_s']:.0f} s -> {args.output}")
    return 0 if counts.get("same run", 0) == args.trials else 1


if __name__ == "__main__":
    sys.exit(main())
