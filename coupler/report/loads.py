"""Wall stresses at the elastic and the rigid wall: PDFs and CDFs (thesis 5.1.2, figure 5.6).

Elastic wall: the loads b [N/m^3] the history keeps for the plate's top layer, as stresses
tau = b dx (5.7: load per volume times particle volume over particle face area), in two sets
of windows: the coupled windows while the top layer is nearly intact (mean damage below
``INTACT_DAMAGE``), and every coupled window before the first detachment (the thesis's "before
rupture"; every coupled window if nothing has detached; the spin-up windows when the solid
never moved). The first set is the one compared with the rigid wall in the numbers: as bonds
break, single particles rattle and their loads spread by orders of magnitude. Rigid wall:
the top wall's shear nu dU/dn (5.3) at every wall point of every flow snapshot, and its normal
stress p - <p> (the pressure level of a closed channel is arbitrary, as the plate's mean normal
load is removed by the coupler). Normal stresses are signed positive into the wall.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupler.scaling import load_to_stress

from .data import RunData

__all__ = ["LoadsResult", "analyse_loads", "elastic_wall_samples", "empirical_cdf", "pdf",
           "plot_loads"]

#: Mean damage of the top layer below which the plate counts as nearly intact.
INTACT_DAMAGE = 0.01
COMPONENTS = ("tau_x", "tau_y", "sigma_n")
LABELS = ("streamwise shear tau_x", "spanwise shear tau_y", "normal stress (into the wall)")


def pdf(samples: np.ndarray, bins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Probability density on ``bins`` (edges): centres and density, integrating to 1 over the
    samples inside the bins."""
    density, edges = np.histogram(samples, bins=bins, density=True)
    return 0.5 * (edges[1:] + edges[:-1]), density


def empirical_cdf(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted samples and F = i/n (i = 1..n)."""
    x = np.sort(samples)
    return x, np.arange(1, x.size + 1) / x.size


def elastic_wall_samples(run: RunData, rows: np.ndarray) -> np.ndarray:
    """``(n, 3)`` stresses [Pa] tau_x, tau_y, sigma_n of the intact top-layer particles."""
    detached = run.detachment_window[run.surface]
    out = []
    for positions, block in run.blocks("surface_loads", rows):
        for position, loads in zip(positions, block, strict=True):
            intact = detached > run.window_index[position]
            tau = load_to_stress(run.to_fluid(loads[intact].astype(np.float64)), run.spacing)
            tau[:, 2] *= -1.0  # positive into the (bottom) wall
            out.append(tau)
    return np.concatenate(out) if out else np.zeros((0, 3))


@dataclass
class LoadsResult:
    """Samples of both walls and the report's numbers."""

    elastic: np.ndarray  # nearly intact phase
    elastic_before_detachment: np.ndarray
    rigid: np.ndarray | None
    numbers: dict[str, Any]


def _summary(samples: np.ndarray) -> dict[str, Any]:
    out = {}
    for c, name in enumerate(COMPONENTS):
        s = samples[:, c]
        s = s[np.isfinite(s)]
        if not s.size:
            out[name] = None
            continue
        out[name] = {"mean": float(s.mean()), "std": float(s.std()), "min": float(s.min()),
                     "max": float(s.max()), "p0.1": float(np.percentile(s, 0.1)),
                     "p99.9": float(np.percentile(s, 99.9)),
                     "fraction_negative": float(np.mean(s < 0)), "n": int(s.size)}
    return out


def analyse_loads(run: RunData, rigid_samples: np.ndarray | None, notes: list[str],
                  surface_damage: np.ndarray) -> LoadsResult:
    """Pick the windows, gather both walls' samples, summarise.

    Parameters
    ----------
    surface_damage : numpy.ndarray
        Mean damage of the top layer per window (from :func:`analyse_damage`).
    """
    first = run.first_detachment
    coupled = np.flatnonzero(run.coupled)
    if coupled.size:
        rows = coupled if first is None else coupled[coupled < first]
        if not rows.size:  # detached in the first coupled window
            rows = coupled[:1]
        which = ("coupled windows before the first detachment" if first is not None
                 else "every coupled window (no detachment yet)")
    else:
        rows = np.arange(run.n_windows)
        which = "spin-up windows (the solid never moved: a rigid plate)"
    intact_rows = rows[surface_damage[rows] < INTACT_DAMAGE]
    if not intact_rows.size:
        intact_rows = rows[:1]
    before = elastic_wall_samples(run, rows)
    elastic = elastic_wall_samples(run, intact_rows)
    if rigid_samples is None or not len(rigid_samples):
        notes.append("rigid-wall stresses missing (no flow snapshot): load PDFs show the "
                     "elastic wall only")
        rigid_samples = None

    def span(r: np.ndarray) -> dict[str, Any]:
        return {"windows": [int(run.window_index[r[0]]), int(run.window_index[r[-1]])],
                "t_solid_s": [float(run.t_solid[r[0]]), float(run.t_solid[r[-1]])],
                "n_windows": len(r)}

    numbers = {
        "elastic_windows": f"top layer nearly intact (mean damage < {INTACT_DAMAGE:g})",
        "elastic_span": span(intact_rows),
        "elastic": _summary(elastic),
        "elastic_before_detachment_windows": which,
        "elastic_before_detachment_span": span(rows),
        "elastic_before_detachment": _summary(before),
        "rigid": None if rigid_samples is None else _summary(rigid_samples),
        "units": "Pa",
    }
    if rigid_samples is not None:
        e, r = numbers["elastic"]["tau_x"], numbers["rigid"]["tau_x"]
        numbers["tau_x_mean_ratio_elastic_rigid"] = e["mean"] / r["mean"]
        numbers["tau_x_p99.9_ratio_elastic_rigid"] = e["p99.9"] / r["p99.9"]
        numbers["tau_x_p0.1_elastic"] = e["p0.1"]
    return LoadsResult(elastic, before, rigid_samples, numbers)


def plot_loads(result: LoadsResult, out: Path) -> Path:
    """PDFs (top row) and CDFs (bottom row) of the three components, means dashed."""
    fig = Figure(figsize=(12, 7.0))
    axes = fig.subplots(2, 3)
    n = result.numbers
    sets = [((f"elastic, nearly intact (windows {n['elastic_span']['windows'][0]}-"
             f"{n['elastic_span']['windows'][1]})"), result.elastic, "tab:blue"),
            ((f"elastic, until the first detachment (windows "
             f"{n['elastic_before_detachment_span']['windows'][0]}-"
             f"{n['elastic_before_detachment_span']['windows'][1]})"),
             result.elastic_before_detachment, "tab:purple")]
    if result.rigid is not None:
        sets.append(("rigid wall (top)", result.rigid, "tab:orange"))
    for c, label in enumerate(LABELS):
        ranges = [np.percentile(s[:, c][np.isfinite(s[:, c])], [0.2, 99.8])
                  for _, s, _ in sets if np.isfinite(s[:, c]).any()]
        if not ranges:
            continue
        lo, hi = min(r[0] for r in ranges), max(r[1] for r in ranges)
        if hi - lo <= 1e-9 * max(abs(lo), abs(hi), 1.0):  # a constant stress (laminar, zero)
            lo, hi = lo - 0.5, hi + 0.5
        bins = np.linspace(lo, hi, 100)
        for name, s, colour in sets:
            v = s[:, c][np.isfinite(s[:, c])]
            if not v.size:
                continue
            x, d = pdf(v, bins)
            axes[0, c].semilogy(x, np.where(d > 0, d, np.nan), "-", color=colour, label=name)
            xc, f = empirical_cdf(v)
            axes[1, c].plot(xc, f, "-", color=colour, label=name)
            for ax in axes[:, c]:
                ax.axvline(v.mean(), color=colour, ls="--", lw=1)
        means = ", ".join(f"{s[:, c][np.isfinite(s[:, c])].mean():.3g}" for _, s, _ in sets
                          if np.isfinite(s[:, c]).any())
        axes[0, c].set_title(f"means (dashed): {means} Pa", fontsize=8)
        axes[0, c].set_ylabel("PDF [1/Pa]")
        axes[1, c].set_ylabel("CDF [-]")
        axes[1, c].set_xlim(lo, hi)
        axes[0, c].set_xlim(lo, hi)
        for ax in axes[:, c]:
            ax.set_xlabel(f"{label} [Pa]")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(sets), fontsize=8)
    fig.suptitle("wall stresses at the elastic and the rigid wall (x range: 0.2-99.8 "
                 "percentiles)", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(out / "loads_pdf_cdf.png", dpi=100)
    return out / "loads_pdf_cdf.png"
