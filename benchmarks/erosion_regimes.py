"""The damping's regimes side by side: the thesis's c read in SI and as Phic, at two resolutions.

From the same start (the reduced erosion scene's shipped flow over the plate at rest, its 50
spin-up windows, the 115-window load ramp), each regime runs until ``--solid-time`` seconds of
solid time (default 6) or until the plate's end (torn: the coupler's instability stop; or eroded
through):

- ``c = 1000 SI``: ``[solid] damping = 1000`` (Phic = 0.04), explicit (every scene until now);
- ``Phic = 1000``: ``damping_number = 1000`` (c = 2.5e7 kg/(m^3 s)), split from the step;
- ``Phic = 30``: ``damping_number = 30`` (c = 7.5e5), split; a value between;

at 40 fluid cells per height (``channel_erosion_reduced.toml``) and at 56
(``channel_erosion_reduced_56.toml``). Per run: how it ended; first broken bond, first
detachment and the time from it to 1000 eroded (solid time); eroded particles against solid
time; the depth of the first 100 detached (solid layers below the surface); the surface's
undulation (rms of the top layer's wall-normal displacement, in solid spacings; its largest
and its last); the lower boundary's stress over the top wall's with its standard error
(:func:`coupler.immersed_wall.budget.plate_stress_ratio`, over the coupled steps); the 99.9th
percentile of the surface shear stress (``erosim report``); wall time per window and
core-hours. Each record is written to ``benchmarks/results/erosion_regimes.json`` as its run
ends (records of other regimes kept), with the thesis's milestones beside them.

    python benchmarks/erosion_regimes.py [--only "Phic = 1000@40" ...] [--solid-time 6]
        [--np 2] [--work runs/regimes] [--restart]
    python benchmarks/erosion_regimes.py --report   # the figure and the table, from the JSON

``--restart`` continues each selected run from its latest checkpoint (runs in pieces).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import tomli_w

from coupler import thesis
from coupler.coupling.history import coupling_start_time, time_since_coupling
from coupler.scaling import Scaling
from coupler.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
SCENES = {"40": ROOT / "workflows" / "scenes" / "channel_erosion_reduced.toml",
          "56": ROOT / "workflows" / "scenes" / "channel_erosion_reduced_56.toml"}
REGIMES = {
    "c = 1000 SI": {"damping": 1000.0, "damping_scheme": "explicit"},
    "Phic = 1000": {"damping_number": 1000.0, "damping_scheme": "split"},
    "Phic = 30": {"damping_number": 30.0, "damping_scheme": "split"},
}
#: the thesis's course (its chapter 5, 96 cells per height, Table 4.1 in the 3 x 1.5 box)
THESIS = {"continuous_damage_from_s": thesis.FIRST_BROKEN_BOND_S,
          "first_rupture_s": thesis.FIRST_DETACHMENT_S,
          "eroded_by_12_95_s": thesis.ERODED_BY_END[0]}
OUTPUT = ROOT / "benchmarks" / "results" / "erosion_regimes.json"
SAMPLE_TIMES = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)


def regime_scene(regime: str, cells: str, solid_time: float, work: Path) -> Path:
    """The scene file of one run: the base scene with the regime's damping and an end time
    ``solid_time`` after its spin-up."""
    base = load_scene(SCENES[cells])
    raw = {k: dict(v) for k, v in base.raw.items()}
    raw["solid"].pop("damping", None)
    raw["solid"].pop("damping_number", None)
    raw["solid"].update(REGIMES[regime])
    state = raw["flow"]["initial_state"]
    raw["flow"]["initial_state"] = str((SCENES[cells].parent / state).resolve())
    # the spin-up's 50 windows take about 1.8 T0 (4 steps of about 0.0088)
    spinup_t0 = raw["coupling"]["spinup_windows"] * 4 * 0.0088
    scaling = Scaling.from_units(base["units"])
    raw["time"]["end_time"] = round(spinup_t0 + float(scaling.time_to_fluid(solid_time)), 3)
    raw["scene"]["name"] = f"regime-{regime.replace(' ', '').replace('=', '')}-{cells}"
    path = work / f"{raw['scene']['name']}.toml"
    path.write_text(tomli_w.dumps(raw))
    return path


def measure(run: Path) -> dict:
    """The run's record from its history, its report and its fluid records."""
    from coupler.immersed_wall.budget import plate_stress_ratio

    report = json.loads((run / "report" / "report.json").read_text())
    r = report["run"]
    with h5py.File(run / "history.h5") as h:
        t = time_since_coupling(h)
        t_couple = float(coupling_start_time(h, len(t)))
        eroded = h["windows/eroded"][:]
        spacing = float(h["static"].attrs["solid_spacing"]) * float(h["static"].attrs["L0"])
        ref = h["static/reference_positions"][:]
        top = ref[:, 2].max()
        detach = h["detachments"][:]
        uz = h["surface_displacement"][:, :, 2]
        timing = h["windows/timing"][:]
        coupled = h["windows/coupled"][:].astype(bool)
        fluid_t = h["windows/time"][:]
    grid = np.arange(0.0, float(t[-1]) + 1e-9, 0.05)
    on = t >= 0
    series = {"t_s": grid.round(3).tolist(),
              "eroded": np.interp(grid, t[on], eroded[on]).round().astype(int).tolist()
              if on.any() else [],
              "undulation_rms_spacings": np.interp(grid, t[on], (uz.std(axis=1) / spacing)[on])
              .round(5).tolist() if on.any() else []}
    first = detach[:100, 2].astype(int) if len(detach) else np.zeros(0, int)
    depth = (top - ref[first, 2]) / spacing
    undulation = uz.std(axis=1) / spacing
    ratio = None
    try:  # the flow's drag on the whole lower boundary over the top wall's, coupled steps
        t0 = float(fluid_t[np.argmax(coupled)]) if coupled.any() else None
        if t0 is not None:
            s = plate_stress_ratio(run, t0, with_base=True)
            ratio = {"ratio": s["ratio"], "standard_error": s["standard_error"],
                     "window_T0": s["window"]}
    except Exception as exc:  # noqa: BLE001 - a record without it says why
        ratio = {"error": f"{type(exc).__name__}: {exc}"}
    loads = report.get("loads", {}).get("elastic", {}).get("tau_x", {})
    wall = float(timing.sum())
    return {
        "solid_time_s": float(t[-1]), "windows": len(t),
        "coupled_windows": int(coupled.sum()), "coupling_start_s": t_couple,
        "first_broken_bond_s": r.get("first_broken_bond_t_solid_s"),
        "first_detachment_s": r.get("first_detachment_t_solid_s"),
        "t_1000_eroded_after_first_s": r.get("t_1000_eroded_after_first_s"),
        "eroded": int(eroded[-1]), "bonds_broken": r.get("bonds_broken"),
        "eroded_at_s": {f"{s:g}": int(eroded[t <= s][-1]) if (t <= s).any() and t[-1] >= s
                        else None for s in SAMPLE_TIMES},
        "first_100_detached_depth_layers": {
            "n": len(depth), "mean": float(depth.mean()) if len(depth) else None,
            "max": float(depth.max()) if len(depth) else None},
        "undulation_rms_spacings": {"largest": float(undulation[coupled].max())
                                    if coupled.any() else None,
                                    "last": float(undulation[-1])},
        "lower_boundary_over_top": ratio,
        "surface_tau_x_p99_9_Pa": loads.get("p99.9"),
        "wall_per_window_s": float(timing[coupled].sum(1).mean()) if coupled.any() else None,
        "wall_s": wall, "core_hours": 2 * wall / 3600, "series": series,
    }


def figure(out: dict, path: Path) -> None:
    """Eroded particles and the surface's undulation against solid time, per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    for item, r in sorted(out["runs"].items()):
        line = "-" if r["cells_per_height"] == 40 else "--"
        t = np.asarray(r["series"]["t_s"])
        a.plot(t, np.maximum(r["series"]["eroded"], 0.8), line, label=item)
        b.plot(t, r["series"]["undulation_rms_spacings"], line, label=item)
    a.set_yscale("log")
    a.axvline(THESIS["first_rupture_s"], color="k", lw=0.8, ls=":")
    a.text(THESIS["first_rupture_s"], 1.2, " thesis: first rupture", fontsize=7)
    a.set(xlabel="solid time since coupling [s]", ylabel="eroded particles (0 drawn at 0.8)",
          title="erosion against time")
    b.set(xlabel="solid time since coupling [s]", ylabel="rms of the top layer's u_z [spacings]",
          title="the surface's undulation")
    a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def table(out: dict) -> str:
    """The runs as a markdown table (docs/results.md, "The damping's regimes")."""
    def f(v: object, fmt: str = ".3g") -> str:
        return "-" if v is None else format(v, fmt) if isinstance(v, float) else str(v)

    head = ("| run | ended | solid time [s] | first bond [s] | first detachment [s] | 1000 "
            "eroded after it [s] | eroded | depth of first 100 [layers] | undulation largest / "
            "last [spacings] | lower boundary / top | tau_x p99.9 [Pa] | wall per window [s] | "
            "core-hours |")
    rows = [head, "|" + "---|" * 13]
    for item, r in sorted(out["runs"].items()):
        ratio = r["lower_boundary_over_top"] or {}
        rr = (f"{ratio['ratio']:.3f} +- {ratio['standard_error']:.3f}" if "ratio" in ratio
              else "-")
        u = r["undulation_rms_spacings"]
        d = r["first_100_detached_depth_layers"]
        ended = ("torn: the fluid cannot follow the markers" if "cannot follow" in r["ended_by"]
                 else "growth watch: the surface wave grew" if "grew" in r["ended_by"]
                 else r["ended_by"])
        rows.append(f"| {item} | {ended} | {f(r['solid_time_s'])} | "
                    f"{f(r['first_broken_bond_s'])} | {f(r['first_detachment_s'])} | "
                    f"{f(r['t_1000_eroded_after_first_s'])} | {r['eroded']} | "
                    f"{f(d['mean'], '.2f')} (max {f(d['max'], '.0f')}) | "
                    f"{f(u['largest'])} / {f(u['last'])} | {rr} | "
                    f"{f(r['surface_tau_x_p99_9_Pa'])} | {f(r['wall_per_window_s'])} | "
                    f"{f(r['core_hours'], '.2f')} |")
    return "\n".join(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", action="append", default=None,
                        help="'REGIME@CELLS', e.g. 'Phic = 1000@40' (repeatable; default all)")
    parser.add_argument("--solid-time", type=float, default=6.0)
    parser.add_argument("--np", type=int, default=2)
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "regimes")
    parser.add_argument("--restart", action="store_true")
    parser.add_argument("--report", action="store_true",
                        help="run nothing: draw benchmarks/results/erosion_regimes.png and print "
                             "the table from the JSON")
    args = parser.parse_args()
    if args.report:
        out = json.loads(OUTPUT.read_text())
        figure(out, OUTPUT.with_suffix(".png"))
        print(table(out))
        return 0
    args.work.mkdir(parents=True, exist_ok=True)
    selected = args.only or [f"{r}@{c}" for c in SCENES for r in REGIMES]
    erosim = Path(sys.executable).parent / "erosim"
    for item in selected:
        regime, cells = item.split("@")
        scene = regime_scene(regime, cells, args.solid_time, args.work)
        run = args.work / scene.stem
        cmd = [str(erosim), "run", str(scene), "-o", str(run), "--np", str(args.np)]
        if args.restart:
            cmd.append("--restart")
        t0 = time.perf_counter()
        with open(args.work / f"{scene.stem}.log", "a") as log:
            code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=False).returncode
            subprocess.run([str(erosim), "report", str(run), "-o", str(run / "report")],
                           stdout=log, stderr=subprocess.STDOUT, check=False)
        tail = (args.work / f"{scene.stem}.log").read_text().splitlines()[-40:]
        ended = next((line for line in reversed(tail) if "stopped" in line or "eroded through"
                      in line), "end time" if code == 0 else f"exit {code}")
        record = {"regime": regime, "cells_per_height": int(cells), **REGIMES[regime],
                  "command": " ".join(["erosim", *cmd[1:]]), "exit_code": code,
                  "ended_by": ended, "run_wall_s": time.perf_counter() - t0,
                  **measure(run)}
        out = json.loads(OUTPUT.read_text()) if OUTPUT.exists() else {}
        out.setdefault("thesis", THESIS)
        out["command"] = "python benchmarks/erosion_regimes.py [--only REGIME@CELLS]"
        out.setdefault("runs", {})[item] = record
        OUTPUT.write_text(json.dumps(out, indent=1) + "\n")
        print(f"[regimes] {item}: {ended}; solid time {record['solid_time_s']:.2f} s, first "
              f"bond {record['first_broken_bond_s']}, first detachment "
              f"{record['first_detachment_s']}, eroded {record['eroded']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
