"""The benchmark figures (matplotlib, Agg): speed-accuracy with the Pareto front, stability
maps, scaling."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np

from .analysis import DETECTED, STABLE, UNDETECTED, pareto_front

__all__ = ["pareto_chart", "scaling_chart", "stability_chart"]

DPI = 90
_STATUS_STYLE = {
    STABLE: {"marker": "o", "color": "tab:green", "label": "stable"},
    DETECTED: {"marker": "X", "color": "tab:orange", "label": "failure detected by the code"},
    UNDETECTED: {"marker": "^", "color": "tab:red", "label": "failure the checks missed"},
}


def pareto_chart(ax, points: Sequence[dict[str, Any]], series_key: str, label_key: str,
                 xlabel: str, ylabel: str, title: str, error_key: str = "error",
                 cost_key: str = "cost") -> np.ndarray:
    """Cost (x) against error (y), log-log, one marker style per series, labels at the points,
    the Pareto front over all points as a line. Returns the front's indices."""
    cost = np.array([p[cost_key] for p in points], float)
    error = np.array([p[error_key] for p in points], float)
    floor = np.nanmin(error[error > 0]) * 0.3 if (error > 0).any() else 1e-16
    shown = np.where(error > 0, error, floor)  # an exact zero is drawn at the bottom
    series = list(dict.fromkeys(p[series_key] for p in points))
    markers = "osD^v<>"
    for k, name in enumerate(series):
        sel = [i for i, p in enumerate(points) if p[series_key] == name]
        ax.scatter(cost[sel], shown[sel], marker=markers[k % len(markers)], s=36,
                   label=str(name), zorder=3)
        for i in sel:
            ax.annotate(str(points[i][label_key]), (cost[i], shown[i]), fontsize=7,
                        xytext=(4, 3), textcoords="offset points")
    front = pareto_front(cost, shown)
    if len(front):
        ax.plot(cost[front], shown[front], "k--", lw=1, zorder=2, label="Pareto front")
        ax.scatter(cost[front], shown[front], s=110, facecolors="none", edgecolors="k",
                   zorder=4)
    _cost_axis(ax, cost)
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return front


def _cost_axis(ax, cost: np.ndarray) -> None:
    """Log scale over a decade or more; a linear axis with plain numbers over less."""
    c = cost[np.isfinite(cost) & (cost > 0)]
    if len(c) and c.max() / c.min() >= 10:
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    else:
        ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%.3g"))


def stability_chart(ax, points: Sequence[dict[str, Any]], x_key: str, row_key: str,
                    xlabel: str, ylabel: str, title: str, log_x: bool = True,
                    bound: float | None = None, bound_label: str = "") -> None:
    """A stability map: the knob on x, one row per setting (series), a marker per outcome."""
    rows = list(dict.fromkeys(p[row_key] for p in points))
    seen = set()
    for p in points:
        style = dict(_STATUS_STYLE[p["status"]])
        label = style.pop("label")
        y = rows.index(p[row_key])
        ax.scatter(p[x_key], y, s=70, label=None if label in seen else label, zorder=3,
                   **style)
        seen.add(label)
    if bound is not None:
        ax.axvline(bound, color="k", ls=":", lw=1, label=bound_label or None)
    ax.set_yticks(range(len(rows)), [str(r) for r in rows])
    ax.set_ylim(-0.6, len(rows) - 0.4)
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def scaling_chart(ax, x: Sequence[float], y: Sequence[float], exponent: float, prefactor: float,
                  xlabel: str, ylabel: str, title: str) -> None:
    """Cost against size, log-log, with the fitted power law."""
    x = np.asarray(x, float)
    ax.loglog(x, y, "o", label="measured")
    xs = np.geomspace(x.min(), x.max(), 50)
    ax.loglog(xs, prefactor * xs**exponent, "k--", lw=1, label=f"fit: cost ~ N^{exponent:.2f}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def save(fig, path: Path) -> Path:
    """Write a figure as PNG and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def figure(ncols: int = 1, width: float = 5.2, height: float = 3.8, nrows: int = 1):
    """A figure of ``nrows`` x ``ncols`` panels; the axes row by row."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows),
                             squeeze=False)
    return fig, [ax for row in axes for ax in row]
