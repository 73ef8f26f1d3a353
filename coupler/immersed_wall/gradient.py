"""The immersed wall against the body-fitted wall through the mean pressure gradient G.

At a held bulk velocity the fluid between two walls needs the pressure gradient G whose force
balances the walls' stresses together: G h = tau_bottom + tau_top (h the fluid's height). A
channel whose two walls are immersed plates (``[plate] walls = 'both'``) and the body-fitted
channel of the same fluid height, box, grid and bulk Re then compare their walls through one
number each: G_immersed / G_body-fitted is the immersed walls' mean stress over the
body-fitted walls'. Unlike the stress of one wall over the other's in one run, which wanders
as the two walls exchange stress, each G is the sum over both walls.

Each G comes from its run's solver logs (:func:`coupler.foam.records.pressure_gradient_series`,
every step, joined over continued runs) with :func:`coupler.timeseries.mean_with_error`'s
standard error on an even sampling; the two runs are independent, so the ratio's relative
error is the two relative errors in quadrature.

Inside the plates, :func:`interior_layers` gives the fluid's plane-mean streamwise velocity
per cell layer, counted from each plate's face down, both plates together, over the written
times: the leak of a forcing that holds the plate's surface and leaves its interior free.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coupler.channel.errors import StatsError
from coupler.channel.geometry import fluid_height, load_channel_geometry
from coupler.channel.reference import RE_TAU_EXPONENT, resolved_wall_gradient
from coupler.foam.records import pressure_gradient_series
from coupler.foam.times import time_directories
from coupler.immersed_wall.budget import averaging_time, plate_layers
from coupler.immersed_wall.series import SAMPLE, load_piece
from coupler.timeseries import mean_with_error

__all__ = ["gradient_ratio", "gradient_statistics", "interior_layers", "ratio_of",
           "resolved_wall_statistics"]

#: the standard error a ratio is sized for: 1.5 % (3 % at two standard errors)
TARGET = 0.015


def gradient_statistics(case: str | Path, t_from: float, t_to: float | None = None,
                        sample: float = SAMPLE) -> dict:
    """G over t_from < t <= t_to (default: the run's end) of one run (its case folder, or its
    series kept by :func:`coupler.immersed_wall.series.keep_piece`): ``mean``, ``sd``,
    ``integral_time``, ``standard_error`` (absolute), ``relative_error``, ``span`` [T0],
    ``fluid_height`` and ``time_for_target``: the averaging time [T0] for a standard error of
    :data:`TARGET` of G (2 T_int sd^2 / (TARGET G)^2).

    Raises
    ------
    StatsError
        When the logs hold no steps in the span, or fewer than 4 samples of ``sample``.
    """
    case = Path(case)
    if case.suffix == ".npz":  # a run kept as its series (coupler.immersed_wall.series)
        t, g, meta = load_piece(case)
        height = meta["fluid_height"]
    else:
        height = fluid_height(case)
        t, g = pressure_gradient_series(case)
    end = (t[-1] if t.size else -math.inf) if t_to is None else t_to
    sel = (t > t_from + 1e-9) & (t <= end + 1e-9)
    if sel.sum() < 2:
        raise StatsError(f"{case}: no solver steps with a pressure gradient in {t_from:g} < t "
                         f"<= {end:g}: run it longer")
    t, g = t[sel], g[sel]
    grid = np.arange(t[0], t[-1], sample)
    if grid.size < 4:
        raise StatsError(f"{case}: {t[0]:g} < t <= {t[-1]:g} holds {grid.size} samples of "
                         f"{sample:g}; at least 4 are needed for an error")
    series = mean_with_error(np.interp(grid, t, g), sample)
    mean = series["mean"]
    return {"case": str(case), "span": [float(t[0]), float(t[-1])],
            "fluid_height": height,
            "mean": mean, "sd": series["sd"], "integral_time": series["integral_time"],
            "standard_error": series["standard_error"],
            "relative_error": series["standard_error"] / abs(mean),
            "time_for_target": averaging_time(series, TARGET, mean)}


def resolved_wall_statistics(reynolds_bulk: float, height: float) -> dict:
    """The resolved wall as a reference run of :func:`ratio_of`: G of
    :func:`coupler.channel.reference.resolved_wall_gradient` at ``reynolds_bulk``, with no
    statistical error (``span`` None) and its ``systematic`` one; ``height`` is the compared
    run's fluid height, which must be 1 (G is in units of U_b and the fluid's height).

    Raises
    ------
    StatsError
        When ``height`` is not 1.
    """
    if not math.isclose(height, 1.0, rel_tol=1e-9):
        raise StatsError(f"the fluid is {height:g} high: the resolved wall's G is for a fluid "
                         "1 high at U_b = 1")
    dns = resolved_wall_gradient(reynolds_bulk)
    return {"scene": f"resolved wall (Moser, Kim & Mansour's Re_tau {dns['anchor']['re_tau']:g}"
                     f" scaled as Re_b^{RE_TAU_EXPONENT:g})", "case": "", "span": None,
            "fluid_height": 1.0, "mean": dns["G"], "sd": 0.0, "integral_time": 0.0,
            "standard_error": 0.0, "relative_error": 0.0, "time_for_target": 0.0,
            "core_hours": 0.0, "command": None, "dns": dns, "systematic": dns["systematic"]}


def gradient_ratio(immersed: str | Path, body_fitted: str | Path, t_from: float,
                   t_to: float | None = None) -> dict:
    """G of the channel with immersed walls over G of the body-fitted channel (each from
    ``t_from`` on): ``ratio``, ``standard_error``, ``time_for_target`` (the averaging time of
    each run [T0] that gives the ratio a standard error of :data:`TARGET`), and each run's
    :func:`gradient_statistics` (``immersed``, ``body_fitted``).

    Raises
    ------
    StatsError
        When the two runs' fluid heights differ (the comparison holds the flow's height), or
        as :func:`gradient_statistics`.
    """
    return ratio_of(gradient_statistics(immersed, t_from, t_to),
                    gradient_statistics(body_fitted, t_from, t_to))


def ratio_of(a: dict, b: dict) -> dict:
    """:func:`gradient_ratio` from the two runs' :func:`gradient_statistics` (``b`` may be a
    recorded run's: the keys ``mean``, ``relative_error``, ``time_for_target`` and
    ``fluid_height`` are read)."""
    if not math.isclose(a["fluid_height"], b["fluid_height"], rel_tol=1e-9):
        raise StatsError(f"{a.get('case')} holds a fluid {a['fluid_height']:g} high between its "
                         f"walls, {b.get('case')} {b['fluid_height']:g}: compare channels of "
                         "one fluid height")
    ratio = a["mean"] / b["mean"]
    # each relative variance is time_for_target TARGET^2 / T: both runs averaged over the sum
    # of their two times give the ratio TARGET
    return {"ratio": ratio,
            "standard_error": abs(ratio) * math.hypot(a["relative_error"], b["relative_error"]),
            "time_for_target": a["time_for_target"] + b["time_for_target"],
            "immersed": a, "body_fitted": b}


def interior_layers(case: str | Path, t_from: float) -> dict:
    """The plane-mean streamwise velocity of the fluid in each cell layer inside the plates of
    a two-plate case, at its written times after ``t_from``: ``depth`` 0 is the layer under a
    plate's face (the surface markers' cells), 1 the one below, ...; at each written time the
    two plates' layers of one depth are averaged (the top plate is the bottom one's mirror),
    then ``mean`` and ``standard_error`` over the written times
    (:func:`coupler.timeseries.mean_with_error` with their spacing), in U_b; ``times`` the
    written times used.

    Raises
    ------
    StatsError
        Without a plate on each wall, or with fewer than 4 written times after ``t_from``.
    """
    case = Path(case)
    g = load_channel_geometry(case)
    inside = round(g.bottom_z / g.dx)
    if inside < 1 or round((g.lz - g.top_z) / g.dx) != inside:
        raise StatsError(f"{case}: no plate on each wall (fluid between z = {g.bottom_z:g} and "
                         f"{g.top_z:g} of 0 .. {g.lz:g}): interior_layers is for [plate] "
                         "walls = 'both'")
    times = [t for t, _ in time_directories(case) if t > t_from + 1e-9]
    if len(times) < 4:
        raise StatsError(f"{case}: {len(times)} written time(s) after t = {t_from:g}; at least "
                         "4 are needed for an error (keep them: [time] purge_write = 0)")
    per_time = []
    for t in times:
        u = plate_layers(case, t).mean[:, 0]
        bottom = u[:inside][::-1]  # from the face down
        top = u[g.nz - inside:]
        per_time.append(0.5 * (bottom + top))
    u = np.array(per_time)
    spacing = float(np.mean(np.diff(times)))
    stats = [mean_with_error(u[:, d], spacing) for d in range(inside)]
    return {"case": str(case), "times": times, "depth": list(range(inside)),
            "mean": [s["mean"] for s in stats],
            "standard_error": [s["standard_error"] for s in stats]}
