"""Does a coupled run's path depend on the coupling scheme? Restart variants from a checkpoint.

Copies a finished coupled run (``--run-dir``) up to its checkpoint at ``--window`` (fields,
solid state, coupler state, history truncated there by the restart), continues each copy with
changed ``[coupling]`` keys for ``--physical`` seconds after coupling, and compares the plate's
path at equal times since coupling started (the history's clock,
:func:`coupler.coupling.history.time_since_coupling`): the top layer's mean streamwise
displacement, the rms of its wall-normal displacement (the undulations) and the broken bonds.
Writes ``benchmarks/results/erosion_variants.json``.

Usage (the variants of README, "Coupled runs")::

    python benchmarks/bench_erosion_variants.py --run-dir runs/erosion_reduced --window 250 \\
        --variant added_mass=0.0 --variant window_steps=1 --physical 0.5
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np
import tomli_w

from coupler.coupling.history import time_since_coupling
from coupler.foam.times import is_time_name, time_slack
from coupler.scaling import Scaling

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
TIMES = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)


def copy_at_checkpoint(src: Path, dst: Path, window: int) -> None:
    """``src`` as it was at its checkpoint ``window``: later checkpoints and fields left out."""
    info = json.loads((src / "checkpoints" / f"coupler_{window}.json").read_text())
    if dst.exists():
        shutil.rmtree(dst)
    skip = {"checkpoints", "after_checkpoint", "report"}
    dst.mkdir(parents=True)
    for item in src.iterdir():
        if item.name in skip or item.name.startswith("processor"):
            continue
        if is_time_name(item.name) and \
                float(item.name) > info["fluid_time"] + time_slack(info["fluid_time"]):
            continue
        (shutil.copytree if item.is_dir() else shutil.copy2)(item, dst / item.name)
    (dst / "checkpoints").mkdir()
    for f in (src / "checkpoints").glob(f"*_{window}.*"):
        shutil.copy2(f, dst / "checkpoints" / f.name)


def path_of(run: Path, spacing: float) -> dict:
    """The plate's path at ``TIMES`` seconds after coupling started
    (:func:`coupler.coupling.history.time_since_coupling`)."""
    with h5py.File(run / "history.h5", "r", locking=False) as h:
        w = h["windows"]
        t = time_since_coupling(h)
        rows = {}
        for target in TIMES:
            i = int(np.searchsorted(t, target))
            if i >= len(t):
                break
            d = h["surface_displacement"][i] / spacing
            rows[f"{target:g}"] = {"ux_mean_dx": float(d[:, 0].mean()),
                                   "uz_rms_dx": float(d[:, 2].std()),
                                   "bonds_broken": int(w["bonds_broken"][i])}
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run-dir", default=str(ROOT / "runs" / "erosion_reduced"))
    parser.add_argument("--window", type=int, default=250, help="checkpoint to start from")
    parser.add_argument("--variant", action="append", default=[], metavar="KEY=VALUE",
                        help="[coupling] key to change (TOML value); repeatable")
    parser.add_argument("--physical", type=float, default=0.5,
                        help="seconds after coupling to run each variant for")
    parser.add_argument("--np", type=int, default=1)
    args = parser.parse_args()
    src = Path(args.run_dir)
    info_src = json.loads((src / "erosim_case.json").read_text())
    scene_values = info_src["scene"]
    with h5py.File(src / "history.h5", "r", locking=False) as h:
        coupled = h["windows/coupled"][:].astype(bool)
        step_t0 = float(np.mean(h["windows/duration"][:][coupled] / h["windows/steps"][:][coupled]))
        scaling = Scaling.from_history_attrs(h["static"].attrs, scene_values["units"])
    domain = scene_values["domain"]
    spacing = float(scaling.position_to_solid(domain["lx"] / domain["nx"]))
    result = {"run_dir": str(src), "window": args.window,
              "baseline": path_of(src, spacing), "variants": {}}
    for variant in args.variant:
        key, value = variant.split("=", 1)
        raw = json.loads(json.dumps(scene_values))
        raw["coupling"][key] = tomllib.loads(f"v = {value}")["v"]
        if raw["flow"].get("initial_state"):  # relative to the original scene file
            raw["flow"]["initial_state"] = str((Path(info_src["scene_file"]).parent
                                                / raw["flow"]["initial_state"]).resolve())
        dst = src.parent / f"{src.name}_{key}_{value}"
        copy_at_checkpoint(src, dst, args.window)
        scene = dst / "variant.toml"
        scene.write_text(tomli_w.dumps(raw))
        windows = math.ceil(scaling.time_to_fluid(args.physical)
                            / (step_t0 * raw["coupling"]["window_steps"]))
        t0 = time.perf_counter()
        cmd = [str(Path(sys.executable).parent / "erosim"), "run", str(scene), "-o", str(dst),
               "--np", str(args.np), "--restart", "--windows", str(windows),
               "--report-every", "60"]
        print(f"[variants] {key} = {value}: {windows} windows from window {args.window}",
              flush=True)
        subprocess.run(cmd, check=False)
        result["variants"][variant] = {"run_dir": str(dst), "windows": windows,
                                       "wall_s": time.perf_counter() - t0,
                                       "path": path_of(dst, spacing)}
    print(f"{'time [s]':>9} " + " ".join(f"{name:>32}" for name in
                                         ["baseline", *result["variants"]]))
    for target in result["baseline"]:
        cells = [result["baseline"][target]] + [v["path"].get(target) for v in
                                               result["variants"].values()]
        print(f"{target:>9} " + " ".join(
            f"{c['ux_mean_dx']:8.3f} {c['uz_rms_dx']:8.3f} {c['bonds_broken']:8d}      "
            if c else f"{'':>32}" for c in cells))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "erosion_variants.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
