"""The thesis's damping read as Phic = 1000: the cost of a coupled window, side by side.

The reduced erosion scene (``channel_erosion_reduced.toml``, from its shipped turbulent state,
the fluid on 2 ranks) with 2 spin-up windows and the loads ramped over 20, for ``--windows``
windows, once per damping setting, in one run:

- ``c = 1000 SI``: ``[solid] damping = 1000`` (Phic = 0.04), explicit: every scene's until now;
- ``Phic = 1000, explicit``: ``damping_number = 1000`` (c = 2.5e7 kg/(m^3 s)), the damping in
  the step's forces, whose step must then resolve 2c / rho_s;
- ``Phic = 1000, split``: the same damping split from the step (``damping_scheme = 'split'``).

Per setting: the wall time per coupled window (the history's timing: fluid, solid, exchange,
coupler) after the first ``--skip`` windows, its parts, the solid's substeps per window, and the
ratio of each to ``c = 1000 SI``. Settings run in the order given by ``--order`` (the first
repeated last, so a drift of the machine shows as the two runs of it differing). Writes
``benchmarks/results/damping_cost.json``.

    python benchmarks/bench_damping.py [--windows 60] [--skip 10] [--ranks 2] [--work DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from coupler.coupling import CoupledRun
from coupler.foam.case import write_case
from coupler.scene import Scene, load_scene, scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "workflows" / "scenes" / "channel_erosion_reduced.toml"
SETTINGS = {
    "c = 1000 SI": {"damping": 1000.0, "damping_scheme": "explicit"},
    "Phic = 1000, explicit": {"damping_number": 1000.0, "damping_scheme": "explicit"},
    "Phic = 1000, split": {"damping_number": 1000.0, "damping_scheme": "split"},
}


def scene_for(setting: dict) -> Scene:
    base = load_scene(SCENE)
    raw = {k: dict(v) for k, v in base.raw.items()}
    raw["solid"].pop("damping", None)
    raw["solid"].pop("damping_number", None)
    raw["solid"].update(setting)
    raw["coupling"].update(spinup_windows=2, load_ramp_windows=20, checkpoint_every=1000)
    return scene_from_dict(raw, SCENE)


def measure(case: Path, skip: int, windows: int) -> dict:
    with h5py.File(case / "history.h5") as h:
        timing = h["windows/timing"][skip:]
        coupled = h["windows/coupled"][skip:].astype(bool)
        steps = h["windows/steps"][skip:]
    timing = timing[coupled]
    with h5py.File(case / "checkpoints" / f"solid_{windows}.h5") as f:
        solid_steps = int(f.attrs["step_count"])
        solid_dt = float(f.attrs["time_step"])
    parts = dict(zip(("fluid", "solid", "exchange", "coupler"), timing.mean(axis=0).tolist(),
                     strict=True))
    return {"windows_timed": len(timing), "wall_per_window_s": float(timing.sum(1).mean()),
            "wall_per_window_median_s": float(np.median(timing.sum(1))),
            "parts_s": parts, "fluid_steps_per_window": float(steps.mean()),
            "solid_time_step_s": solid_dt, "solid_steps_total": solid_steps}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--windows", type=int, default=60)
    parser.add_argument("--skip", type=int, default=10, help="windows left out of the timing")
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--order", default="c = 1000 SI;Phic = 1000, split;"
                        "Phic = 1000, explicit;c = 1000 SI")
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "bench_damping")
    parser.add_argument("-o", "--output", type=Path,
                        default=ROOT / "benchmarks" / "results" / "damping_cost.json")
    args = parser.parse_args()
    runs = []
    for k, name in enumerate(args.order.split(";")):
        case = args.work / f"{k}"
        shutil.rmtree(case, ignore_errors=True)
        scene = scene_for(SETTINGS[name])
        scene["coupling"]["checkpoint_every"] = args.windows  # one checkpoint: the solid's clock
        write_case(scene, case, nranks=args.ranks)
        t0 = time.perf_counter()
        CoupledRun(case, nranks=args.ranks, stream=None).run(max_windows=args.windows)
        result = {"setting": name, **SETTINGS[name], "solid_damping_si": scene["solid"]["damping"],
                  "run_wall_s": time.perf_counter() - t0, **measure(case, args.skip, args.windows)}
        runs.append(result)
        print(f"[damping] {name}: {result['wall_per_window_s']:.3f} s a window (solid "
              f"{result['parts_s']['solid']:.3f} s, fluid {result['parts_s']['fluid']:.3f} s), "
              f"solid step {result['solid_time_step_s']:.3g} s", flush=True)
        shutil.rmtree(case, ignore_errors=True)
    base = [r["wall_per_window_s"] for r in runs if r["setting"] == "c = 1000 SI"]
    reference = float(np.mean(base))
    for r in runs:
        r["wall_over_si"] = r["wall_per_window_s"] / reference
    out = {"command": f"python benchmarks/bench_damping.py --windows {args.windows} --skip "
                      f"{args.skip} --ranks {args.ranks}",
           "scene": "channel_erosion_reduced.toml, spinup_windows 2, load_ramp_windows 20",
           "si_runs_spread": (max(base) - min(base)) / reference if len(base) > 1 else None,
           "runs": runs}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=1) + "\n")
    for r in runs:
        print(f"[damping] {r['setting']}: {r['wall_over_si']:.2f} x c = 1000 SI")
    print(f"[damping] -> {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
