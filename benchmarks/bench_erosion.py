"""Analyse a coupled erosion run: first rupture, eroded particles against time, time split.

Reads ``RUN_DIR/history.h5`` (also while the run goes on: the file is opened without locking)
and writes ``benchmarks/results/<name>.json`` and ``<name>_eroded.png``: fluid steps and time
to the first broken bond and to the first detached particle, where the first detachment sits,
eroded particles and broken bonds against time, and the wall-time split between fluid, solid,
exchange and coupler (aim: everything but the fluid at most 30 % of the fluid's time).

Usage::

    python benchmarks/bench_erosion.py [--run-dir runs/erosion_reduced] [--name erosion_reduced]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import h5py
import numpy as np

from coupler.coupling.history import DETACHMENT, TIMING, time_since_coupling
from coupler.scaling import Scaling

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"


def analyse(run_dir: Path) -> dict:
    """The numbers of ``benchmarks/results/<name>.json``; times are counted from the start of
    the solid (:func:`coupler.coupling.history.time_since_coupling`)."""
    with h5py.File(run_dir / "history.h5", "r", locking=False) as h:
        w = {k: h["windows"][k][:] for k in h["windows"]}
        det = h["detachments"][:]
        scaling = Scaling.from_history_attrs(h["static"].attrs)
        dx = float(h["static"].attrs["dx"])
        anchored = h["static/anchored"][:].astype(bool)
        t = time_since_coupling(h, scaling=scaling)
    coupled = w["coupled"].astype(bool)
    steps = np.cumsum(w["steps"])
    start = int(np.argmax(coupled)) if coupled.any() else len(coupled)
    out: dict = {"windows": len(w["index"]), "coupled_from_window": start,
                 "fluid_steps": int(steps[-1]) if len(steps) else 0,
                 "time_T0": float(w["time"][-1]) if len(steps) else 0.0,
                 "eroded": int(w["eroded"][-1]) if len(steps) else 0,
                 "bonds_broken": int(w["bonds_broken"][-1]) if len(steps) else 0}
    first_bond = np.flatnonzero(w["bonds_broken"] > 0)
    if len(first_bond):
        i = int(first_bond[0])
        out["first_bond_break"] = {"window": i, "fluid_step": int(steps[i]),
                                   "time_after_coupling_s": float(t[i])}
    if len(det):
        first = det[0]
        i = int(first[DETACHMENT.window])
        position_l0 = scaling.position_to_fluid(first[DETACHMENT.position])
        out["first_detachment"] = {
            "window": i, "fluid_step": int(steps[i]),
            "time_after_coupling_s": float(t[i]),
            "position_L0": position_l0.tolist(),
            "position_dx": (position_l0 / dx).tolist(),
            "load_N_per_m3": first[DETACHMENT.load].tolist()}
        thousand = np.flatnonzero(w["eroded"] >= 1000)
        if len(thousand):
            j = int(thousand[0])
            out["eroded_1000"] = {"window": j, "time_after_coupling_s": float(t[j]),
                                  "time_after_first_detachment_s": float(t[j] - t[i])}
    if len(steps):
        out["end"] = {"window": int(w["index"][-1]), "time_after_coupling_s": float(t[-1]),
                      "eroded": int(w["eroded"][-1]), "free_particles": int((~anchored).sum())}
    split = w["timing"][coupled].sum(axis=0) if coupled.any() else np.zeros(len(TIMING))
    out["wall_time_split_s"] = dict(zip(TIMING._fields, split.tolist(), strict=True))
    fluid = split[TIMING.fluid]
    others = sum(split[column] for column in (TIMING.solid, TIMING.exchange, TIMING.coupler))
    out["others_over_fluid"] = float(others / fluid) if fluid > 0 else None
    out["series"] = {"time_s": t.tolist(),
                     "eroded": w["eroded"].tolist(), "bonds_broken": w["bonds_broken"].tolist()}
    return out


def plot(result: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    t = np.array(s["time_s"])
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(t, s["eroded"], label="eroded particles (damage 1)")
    ax.set_xlabel("time since coupling started [s]")
    ax.set_ylabel("eroded particles [-]")
    ax2 = ax.twinx()
    ax2.plot(t, s["bonds_broken"], color="C1", ls="--", label="broken bonds")
    ax2.set_ylabel("broken bonds [-]")
    fig.legend(loc="upper left", bbox_to_anchor=(0.12, 0.88), fontsize=8)
    ax.set_title(title)
    ax.set_xlim(left=0)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run-dir", default=str(ROOT / "runs" / "erosion_reduced"))
    parser.add_argument("--name", default="erosion_reduced")
    args = parser.parse_args()
    result = analyse(Path(args.run_dir))
    result["run_dir"] = args.run_dir
    result["date"] = time.strftime("%Y-%m-%d %H:%M")
    RESULTS.mkdir(parents=True, exist_ok=True)
    plot(result, RESULTS / f"{args.name}_eroded.png", "Reduced erosion scene: erosion history")
    (RESULTS / f"{args.name}.json").write_text(json.dumps(result, indent=2) + "\n")
    summary = {k: v for k, v in result.items() if k != "series"}
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
