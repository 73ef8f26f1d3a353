"""The coupled scenes' wall at rest: its budgets in ``ibm.json`` pooled, and their figure.

Each budget is one run of the reduced erosion scene's plate held at rest under its turbulent
flow (``erosim wall``, or the earlier runs made by hand the same way), written by ``python
benchmarks/bench_ibm.py --parts "" --budget CASE --average-from T --budget-name NAME`` as
``budget_<NAME>``, NAME = ``thesis_lattice_<forcing>_at_rest_<cells>``. This script writes

- ``budget_pools_<cells>`` into ``ibm.json``: per group of forcings (:data:`POOLS`: the plate's
  interior fluid held or free) the weighted mean of the lower boundary / top wall ratio at the
  written times with its standard error (if the group's runs share one true ratio), the two
  groups' separation and every pair of runs', in standard errors;
- ``benchmarks/results/ibm_at_rest.png``: per forcing and grid the lower boundary (plate + the
  wall under it: the flow's drag on the plate, the solid's load with ``[coupling] solid_load =
  "lower_boundary"``) and the plate's markers alone (the solid's load with ``"markers"``), each
  over the same run's top wall, mean +- 1 standard error, against the 3 % band.

Usage::

    python benchmarks/wall_at_rest.py
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"

#: Forcings by whether they hold the plate's interior fluid, per grid (cells per height)
POOLS = {
    40: {"held": ("every_layer", "held_interior_2", "held_interior_3",
                  "held_interior_2_tangential"),
         "free": ("top_layer", "top_layer_long", "slip_base")},
    56: {"free": ("top_layer", "slip_base")},
}

LABELS = {"top_layer": "top layer (the scenes')", "top_layer_long": "top layer, 2nd run",
          "slip_base": "top layer, slip base", "every_layer": "every layer",
          "held_interior_2": "held from 2", "held_interior_3": "held from 3",
          "held_interior_2_tangential": "held from 2, tangential"}


def budget(result: dict, forcing: str, cells: int) -> dict:
    key = f"budget_thesis_lattice_{forcing}_at_rest_{cells}"
    if key not in result:
        raise SystemExit(f"ibm.json has no {key}: run erosim wall on the scene with that forcing, "
                         "then python benchmarks/bench_ibm.py --parts '' --budget CASE "
                         f"--average-from 5 --budget-name thesis_lattice_{forcing}_at_rest_{cells}")
    return result[key]


def pool(result: dict, cells: int) -> dict:
    """The :data:`POOLS` of one grid: each group's weighted mean lower boundary / top wall
    (written times) with its standard error; with two groups their separation; every pair of
    runs' separation, in standard errors."""
    ratio = {}
    for names in POOLS[cells].values():
        for name in names:
            b = budget(result, name, cells)
            ratio[name] = (b["snapshot_lower_over_top"], b["snapshot_lower_over_top_se"])
    out: dict = {}
    for group, names in POOLS[cells].items():
        weights = np.array([1.0 / ratio[n][1] ** 2 for n in names])
        means = np.array([ratio[n][0] for n in names])
        out[group] = {"runs": list(names), "mean": float(weights @ means / weights.sum()),
                      "standard_error": float(1.0 / math.sqrt(weights.sum()))}
        out[group]["from_1_in_standard_errors"] = \
            (out[group]["mean"] - 1.0) / out[group]["standard_error"]
    line = "; ".join(f"{g} {v['mean']:.3f} +- {v['standard_error']:.3f}"
                     for g, v in out.items())
    if len(out) == 2:
        pa, pb = out.values()  # free - held
        out["separation_in_standard_errors"] = (pb["mean"] - pa["mean"]) / \
            math.hypot(pa["standard_error"], pb["standard_error"])
        line += f"; {out['separation_in_standard_errors']:.1f} standard errors apart"
    names = list(ratio)
    out["pairs_in_standard_errors"] = {
        f"{a} - {b}": (ratio[a][0] - ratio[b][0]) / math.hypot(ratio[a][1], ratio[b][1])
        for i, a in enumerate(names) for b in names[i + 1:]}
    pairs = out["pairs_in_standard_errors"].values()
    print(f"[wall] {cells} cells, lower boundary / top wall: {line}; pairs over 2 standard "
          f"errors: {sum(abs(z) > 2 for z in pairs)} of {len(out['pairs_in_standard_errors'])}")
    return out


def plot(result: dict, path: Path) -> Path:
    """Per forcing and grid, the lower boundary's and the markers' stress over the top wall's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = [n for n in LABELS if any(n in names for p in POOLS.values() for names in p.values())]
    fig, ax = plt.subplots(figsize=(9, 4.4))
    for shift, (cells, colour) in zip((-0.12, 0.12), ((40, "C0"), (56, "C3")), strict=True):
        present = [n for n in order if any(n in g for g in POOLS[cells].values())]
        x = np.array([order.index(n) for n in present]) + shift
        b = [budget(result, n, cells) for n in present]
        ax.errorbar(x, [v["snapshot_lower_over_top"] for v in b],
                    yerr=[v["snapshot_lower_over_top_se"] for v in b], fmt="o", color=colour,
                    capsize=3, label=f"{cells} cells: lower boundary (markers + wall under)")
        ax.errorbar(x + 0.05, [v["snapshot_plate_over_top"] for v in b],
                    yerr=[v["snapshot_plate_over_top_se"] for v in b], fmt="s", mfc="none",
                    color=colour, capsize=3, ms=4, label=f"{cells} cells: markers alone")
    ax.axhspan(0.97, 1.03, color="0.88", label="within 3 % of the rigid wall")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xticks(range(len(order)), [LABELS[n] for n in order], rotation=20, ha="right",
                  fontsize=8)
    ax.set(ylabel="stress / same run's top wall",
           title="the coupled scenes' wall at rest (written times, mean +- 1 standard error)")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main() -> int:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args()
    out_path = RESULTS / "ibm.json"
    result = json.loads(out_path.read_text())
    for cells in POOLS:
        result[f"budget_pools_{cells}"] = pool(result, cells)
    print(f"[wall] wrote {plot(result, RESULTS / 'ibm_at_rest.png')}")
    result["date"] = time.strftime("%Y-%m-%d %H:%M")
    out_path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"[wall] wrote {out_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
