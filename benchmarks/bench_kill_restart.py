"""A coupler killed at random moments restarts from its last checkpoint, every time.

Runs the small laminar coupled scene (``coupled_laminar_shear.toml``, checkpoints every 5
windows), SIGKILLs the coupler at a random moment 0-0.3 s after its window-10 checkpoint appears
(it is then writing the next windows' history rows: the kill lands inside writes), kills what
is left of its solvers, restarts with ``CoupledRun(..., restart=True)`` for 2 windows and checks
that the history is readable in full and continues from the checkpoint. Seeded; bounded by
``--trials``; loopback only. Writes ``benchmarks/results/kill_restart.json``.

    python benchmarks/bench_kill_restart.py [--trials 20] [--seed 1] [--work DIR]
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
import tomllib
from pathlib import Path

import h5py

from coupler.coupling import CoupledRun
from coupler.foam.case import write_case
from coupler.scene import scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "coupled_laminar_shear.toml"


def trial(case: Path, delay: float) -> dict:
    raw = tomllib.loads(SCENE.read_text())
    raw["time"]["end_time"] = 5000.0
    raw["coupling"]["checkpoint_every"] = 5
    shutil.rmtree(case, ignore_errors=True)
    write_case(scene_from_dict(raw), case)
    code = f"from coupler.coupling import CoupledRun; CoupledRun({str(case)!r}, stream=None).run()"
    coupler = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    target = case / "checkpoints" / "coupler_10.json"
    deadline = time.monotonic() + 120
    while not target.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(delay)
    os.kill(coupler.pid, signal.SIGKILL)
    coupler.wait()
    subprocess.run(["pkill", "-9", "-f", str(case)], check=False)  # its solvers
    time.sleep(0.5)
    try:
        run = CoupledRun(case, stream=None, restart=True)
        summary = run.run(max_windows=2)
        with h5py.File(case / "history.h5") as h:
            index = h["windows/index"][:]
            for name in ("damage", "surface_loads", "surface_displacement"):
                h[name][:]  # every row readable
        ok = summary.windows == 2 and int(index[-1]) == run.restart_window + 1
        return {"delay_s": delay, "outcome": "restarted" if ok else "wrong continuation",
                "checkpoint": run.restart_window}
    except Exception as exc:  # noqa: BLE001 - every failure is a result here
        return {"delay_s": delay, "outcome": "failed", "error": f"{type(exc).__name__}: {exc}"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "kill_restart")
    parser.add_argument("-o", "--output", type=Path,
                        default=ROOT / "benchmarks" / "results" / "kill_restart.json")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    t0 = time.perf_counter()
    results = []
    for k in range(args.trials):
        results.append(trial(args.work / str(k), rng.uniform(0.0, 0.3)))
        print(f"[kill-restart] trial {k}: {results[-1]['outcome']}", flush=True)
    counts = {}
    for r in results:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    out = {"command": f"python benchmarks/bench_kill_restart.py --trials {args.trials} "
                      f"--seed {args.seed}",
           "trials": args.trials, "outcomes": counts, "wall_s": time.perf_counter() - t0,
           "results": results}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=1) + "\n")
    print(f"[kill-restart] {counts} in {out['wall_s']:.0f} s -> {args.output}")
    return 0 if counts.get("restarted", 0) == args.trials else 1


if __name__ == "__main__":
    sys.exit(main())
