"""A run's erosion law on its own (``erosim law``): v_er = k_d (tau - tau_c) (thesis 5.11).

The law is fitted as the report's erosion section fits it (:func:`.erosion.analyse_erosion`:
sector heights from the detachments, the stress of the surface the fluid sees, time bins, the
least-squares line of the bins that erode, standard errors from its residual). Here it stands
alone: one line per region with tau_c and k_d and their standard errors, whether the law is
determined and why not, the thesis's law beside it with the ratio, the bins' data in a figure
(v_er against tau, per time bin, with the fitted line and the thesis's), and a JSON.

A law is determined when k_d lies more than two standard errors above zero and tau_c's
standard error is under half of tau_c (:func:`.erosion.determination`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .data import open_run
from .erosion import (
    DEFAULT_SECTORS,
    THESIS_K_D,
    THESIS_TAU_C,
    Region,
    analyse_erosion,
    determination,
)
from .figures import save

__all__ = ["law_line", "ratio_to", "run_law"]

def ratio_to(value: float, error: float, reference: tuple[float, float]) -> tuple[float, float]:
    """value / reference and its standard error (independent errors, first order)."""
    r = value / reference[0]
    return r, abs(r) * math.hypot(error / value if value else math.inf,
                                  reference[1] / reference[0])


def law_line(series: dict[str, Any]) -> str:
    """One line: the region, tau_c and k_d with their errors, determined or why not."""
    head = f"{series['region']}:"
    fit = series.get("fit")
    if fit is None:
        return f"{head} not determined: {series.get('skipped', determination(None))}"
    values = (f"tau_c = {fit['tau_c']:.3g} +- {fit['tau_c_se']:.2g} Pa, k_d = "
              f"{fit['k_d']:.3g} +- {fit['k_d_se']:.2g} m^2 s/kg from {fit['n']} of "
              f"{series['bins']} time bins")
    why = determination(fit)
    if why is not None:
        return f"{head} {values}; not determined: {why}"
    rt, rte = ratio_to(fit["tau_c"], fit["tau_c_se"], THESIS_TAU_C)
    rk, rke = ratio_to(fit["k_d"], fit["k_d_se"], THESIS_K_D)
    return (f"{head} {values}; determined (thesis: tau_c = {THESIS_TAU_C[0]} +- "
            f"{THESIS_TAU_C[1]} Pa, k_d = {THESIS_K_D[0]:.3g} +- {THESIS_K_D[1]:.2g}; ratios "
            f"{rt:.3g} +- {rte:.2g} and {rk:.3g} +- {rke:.2g})")


def _plot(region_series: list[dict[str, Any]], out: Path) -> Path | None:
    with_bins = [s for s in region_series if "bin_tau" in s]
    if not with_bins:
        return None
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.add_subplot()
    taus = []
    for s in with_bins:
        tau, v = s["bin_tau"], s["bin_v"]
        eroding = (v > 0) & np.isfinite(tau)
        dots = ax.plot(tau[eroding], v[eroding], "o", label=f"{s['region']}: bins that erode")
        ax.plot(tau[~eroding], v[~eroding], "o", mfc="none", color=dots[0].get_color(),
                label="bins that do not")
        taus.append(tau[np.isfinite(tau)])
        fit = s.get("fit")
        if fit is not None:
            grid = np.linspace(np.nanmin(tau), np.nanmax(tau), 50)
            ax.plot(grid, fit["k_d"] * (grid - fit["tau_c"]), "-", color=dots[0].get_color(),
                    label=f"fit ({'determined' if determination(fit) is None else 'not determined'})")
    every = np.concatenate(taus) if taus else np.array([0.0])
    grid = np.linspace(min(0.0, float(every.min())), max(THESIS_TAU_C[0] * 2, float(every.max())),
                       50)
    ax.plot(grid, THESIS_K_D[0] * np.clip(grid - THESIS_TAU_C[0], 0.0, None), "k--",
            label="thesis (5.11)")
    ax.set_xlabel("tau, the surface's streamwise wall shear stress [Pa]")
    ax.set_ylabel("v_er, the surface's fall [m/s]")
    ax.legend(fontsize=7)
    return save(fig, out / "law.png")


def run_law(run_dir: str | Path, out_dir: str | Path | None = None,
            regions: list[Region] | None = None,
            sectors: tuple[int, int] = DEFAULT_SECTORS) -> dict[str, Any]:
    """Fit the run's erosion law, write ``law.json`` and ``law.png`` to ``out_dir`` (default
    ``RUN_DIR/law``); the JSON's ``lines`` are what ``erosim law`` prints."""
    run = open_run(run_dir)
    notes = list(run.notes)
    result = analyse_erosion(run, notes, regions, sectors)
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "law"
    out.mkdir(parents=True, exist_ok=True)
    lines = [law_line(s) for s in result.region_series]
    if not lines:
        lines = [f"no region: {notes[-1] if notes else 'nothing to fit'}"]
    record: dict[str, Any] = {
        "run": str(run.run_dir), "lines": lines, "notes": notes,
        "thesis": {"tau_c_Pa": list(THESIS_TAU_C), "k_d_m2s_per_kg": list(THESIS_K_D)},
        "regions": [], "figure": None}
    for s in result.region_series:
        entry = {k: v for k, v in s.items() if not isinstance(v, np.ndarray)}
        for key in ("bin_t", "bin_tau", "bin_v"):
            if key in s:
                entry[key] = [float(x) for x in s[key]]
        entry["determined"] = determination(s.get("fit")) is None
        record["regions"].append(entry)
    figure = _plot(result.region_series, out)
    record["figure"] = str(figure) if figure is not None else None
    record["json"] = str(out / "law.json")
    (out / "law.json").write_text(json.dumps(record, indent=1, default=float) + "\n")
    return record
