"""One material's erosion law from runs at several flow speeds (``erosim law RUN RUN ...``).

As a laboratory erosion test run at several heads, each run of the ladder gives one point:
the plate's mean erosion velocity v_er (the fall of its mean column height, thesis 5.10) over
its eroding span, against the mean wall stress the flow puts on the plate over the same
span (the streamwise force on the plate over its plan area: the bed shear stress, form drag
of the eroded surface included). The law v_er = k_d (tau - tau_c) (2.1, 5.11) is the line
through the runs that erode; a run that does not erode bounds tau_c from below.

A single run's bins (:mod:`.erosion`) see one flow: their stresses differ only by the
turbulence and the surface's evolution, so the line through them has little lever arm. A
ladder changes the stress itself: the same non-dimensional flow under another velocity scale
U0 (its stresses in SI scale with U0^2) over the same material in SI.

The eroding span of a run begins when the mean depth passes :data:`SPAN_FROM` of the free
plate's height (past the onset) and ends at the end of the run or when it passes
:data:`SPAN_TO` (before the anchored layers shape the surface). v_er is the least-squares
slope of the mean depth over the span; its standard error is that of the mean of the slopes
of :data:`BATCHES` equal parts of the span (an erosion that speeds up or slows down within the
span widens it). The stress's error is :func:`coupler.timeseries.mean_with_error`'s (the
force's own integral time). The line is fitted with the points' errors (v's, and tau's through
the slope: the effective variance), each standard error scaled up by sqrt(chi^2 / dof) when
the points scatter more than their errors allow.

Beside the line, the law without a threshold, v = k tau, and each point's rate per stress
v / tau: the damped PMB plate's rate, once it erodes, is nearly proportional to its stress
(``benchmarks/creep_erosion.py`` shows the plate alone under a steady stress).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupler.timeseries import mean_with_error

from .data import RunData, open_run
from .erosion import THESIS_K_D, THESIS_TAU_C, determination
from .figures import save
from .law import ratio_to

__all__ = ["SPAN_FROM", "SPAN_TO", "erosion_point", "fit_ladder", "fit_proportional",
           "ladder_law"]

#: The eroding span starts when the mean depth passes this share of the free plate's height.
SPAN_FROM = 0.05
#: ... and ends when it passes this share (or at the run's end).
SPAN_TO = 0.6
#: Parts of the span whose slopes give v_er's standard error.
BATCHES = 4
#: The material and grid a ladder's runs share: (section, key).
SHARED = (("solid", "youngs_modulus"), ("solid", "density"), ("solid", "fracture_energy"),
          ("solid", "damping"), ("solid", "horizon_ratio"), ("solid", "calibration"),
          ("solid", "dynamics"), ("plate", "height"), ("plate", "solid_layers"),
          ("domain", "nx"), ("domain", "ny"), ("domain", "nz"), ("units", "length"),
          ("flow", "reynolds_bulk"))


def _mean_depth(run: RunData) -> np.ndarray:
    """The plate's mean depth of erosion [m] per window: h_p minus the mean column height."""
    detached = run.detachment_window
    depth = np.zeros(run.n_windows)
    last, value = None, 0.0
    for r, w in enumerate(run.window_index):
        eroded = detached <= w
        count = int(eroded.sum())
        if count != last:  # the heights change only where particles left
            value = run.plate_height - float(run.column_heights(eroded).mean())
            last = count
        depth[r] = value
    return depth


def _mean_stress(t: np.ndarray, tau: np.ndarray) -> dict[str, float]:
    """:func:`mean_with_error` of a stress sampled per window, on a uniform grid in time."""
    dt = float(np.median(np.diff(t)))
    return mean_with_error(np.interp(np.arange(t[0], t[-1], dt), t, tau), dt)


def _slope(t: np.ndarray, d: np.ndarray) -> float:
    return float(np.polyfit(t, d, 1)[0])


def _onset(run: RunData) -> dict[str, float | None]:
    """Solid time [s] of the run's first broken bond and first detachment (None: not yet)."""
    broken = np.flatnonzero(np.asarray(run.bonds_broken) > 0)
    first = run.first_detachment
    return {"first_broken_bond_s": float(run.t_solid[broken[0]]) if broken.size else None,
            "first_detachment_s": float(run.t_solid[first]) if first is not None else None}


def erosion_point(run: RunData) -> dict[str, Any]:
    """The run's point of the ladder: ``tau``, ``tau_se`` [Pa], ``v``, ``v_se`` [m/s] over
    its eroding span (``span_s``, solid time; ``windows``), ``eroding`` (False: the mean
    depth never passed :data:`SPAN_FROM` of the plate, ``tau`` is then the whole coupled
    run's and bounds tau_c from below), the run's U0 [m/s] and its onset
    (``first_broken_bond_s``, ``first_detachment_s``: solid time, None if not reached;
    ``tau_intact``, ``tau_intact_se``: the mean stress over the coupled windows before the
    first detachment, the intact plate's, which the onset saw)."""
    t = run.t_solid
    depth = _mean_depth(run)
    h_p = run.plate_height
    tau_all = run.plate_stress
    out: dict[str, Any] = {"run": str(run.run_dir), "scene": run.scene["scene"]["name"],
                           "velocity_m_s": float(run.scene["units"]["velocity"]),
                           "t_solid_last_s": float(t[-1]), "depth_last_m": float(depth[-1]),
                           "plate_height_m": float(h_p), **_onset(run)}
    start = np.flatnonzero(depth >= SPAN_FROM * h_p)
    if start.size:
        past = np.flatnonzero(depth >= SPAN_TO * h_p)
        r1 = int(past[0]) if past.size else run.n_windows - 1
        rows = np.arange(int(start[0]), r1 + 1)
        out["eroding"] = True
    else:
        rows = np.flatnonzero(run.coupled > 0)
        out["eroding"] = False
    if rows.size < 4 * BATCHES:
        out["skipped"] = (f"{rows.size} windows in the {'eroding ' if out['eroding'] else ''}"
                          f"span, fewer than {4 * BATCHES}: run it longer")
        return out
    ts, ds = t[rows], depth[rows]
    stress = _mean_stress(ts, tau_all[rows])
    first = run.first_detachment
    intact = np.flatnonzero(run.coupled > 0)
    intact = intact[intact < first] if first is not None else intact
    if intact.size >= 4 * BATCHES:  # the intact plate's: the stress the onset saw
        before = _mean_stress(t[intact], tau_all[intact])
        out.update(tau_intact=before["mean"], tau_intact_se=before["standard_error"])
    out.update(tau=stress["mean"], tau_se=stress["standard_error"],
               tau_integral_time_s=stress["integral_time"],
               span_s=[float(ts[0]), float(ts[-1])], windows=[int(run.window_index[rows[0]]),
                                                             int(run.window_index[rows[-1]])])
    if out["eroding"]:
        parts = np.array_split(np.arange(rows.size), BATCHES)
        slopes = [_slope(ts[p], ds[p]) for p in parts]
        out.update(v=_slope(ts, ds), v_se=float(np.std(slopes, ddof=1) / math.sqrt(BATCHES)),
                   v_batches=slopes)
        rate, rate_se = ratio_to(out["v"], out["v_se"], (out["tau"], out["tau_se"]))
        out.update(rate_per_stress=rate, rate_per_stress_se=rate_se)
    else:
        out.update(v=0.0, v_se=0.0)
    return out


def _effective_variance_fit(x: np.ndarray, tau_se: np.ndarray, v: np.ndarray,
                            v_se: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Weighted least squares v = x @ coef, the weights 1 / (v_se^2 + slope^2 tau_se^2) with
    the slope the last coefficient (the weights depend on it: iterated to a fixed point):
    (coef, covariance scaled up by chi^2 / dof when the points scatter more than their errors
    allow, chi^2, dof)."""
    slope = np.linalg.lstsq(x, v, rcond=None)[0][-1]
    for _ in range(50):
        w = 1.0 / np.maximum(v_se**2 + slope**2 * tau_se**2, 1e-300)
        cov = np.linalg.inv(x.T @ (w[:, None] * x))
        coef = cov @ (x.T @ (w * v))
        done = abs(coef[-1] - slope) <= 1e-12 * abs(coef[-1])
        slope = coef[-1]
        if done:
            break
    chi2 = float(np.sum(w * (v - x @ coef) ** 2))
    dof = v.size - x.shape[1]
    if dof > 0 and chi2 / dof > 1.0:
        cov = cov * (chi2 / dof)
    return coef, cov, chi2, dof


def fit_ladder(tau: np.ndarray, tau_se: np.ndarray, v: np.ndarray,
               v_se: np.ndarray) -> dict[str, Any] | None:
    """v = k_d (tau - tau_c) through points with errors in both (effective variance
    v_se^2 + k_d^2 tau_se^2); None below 2 points. Keys as
    :func:`.erosion.fit_erosion_law`'s, with ``chi2_dof`` (None with no degree of freedom)."""
    tau, tau_se, v, v_se = (np.asarray(a, float) for a in (tau, tau_se, v, v_se))
    n = tau.size
    if n < 2 or np.ptp(tau) == 0:
        return None
    (a, b), cov, chi2, dof = _effective_variance_fit(np.column_stack([np.ones(n), tau]),
                                                     tau_se, v, v_se)
    if b == 0:
        return None
    gradient = np.array([-1.0 / b, a / b**2])
    return {"tau_c": float(-a / b),
            "tau_c_se": math.sqrt(max(float(gradient @ cov @ gradient), 0.0)),
            "k_d": float(b), "k_d_se": math.sqrt(max(float(cov[1, 1]), 0.0)), "n": int(n),
            "intercept": float(a), "chi2_dof": chi2 / dof if dof > 0 else None}


def fit_proportional(tau: np.ndarray, tau_se: np.ndarray, v: np.ndarray,
                     v_se: np.ndarray) -> dict[str, Any] | None:
    """v = k tau (no threshold) through points with errors in both (effective variance);
    None without a positive stress. ``k``, ``k_se`` (scaled up by sqrt(chi^2 / dof) when the
    points scatter more than their errors allow), ``n``, ``chi2_dof`` (None for one point)."""
    tau, tau_se, v, v_se = (np.asarray(a, float) for a in (tau, tau_se, v, v_se))
    if not np.any(tau > 0):
        return None
    (k,), cov, chi2, dof = _effective_variance_fit(tau[:, None], tau_se, v, v_se)
    return {"k": float(k), "k_se": math.sqrt(float(cov[0, 0])), "n": int(tau.size),
            "chi2_dof": chi2 / dof if dof > 0 else None}


def _proportional_line(eroding: list[dict[str, Any]]) -> tuple[dict[str, Any] | None,
                                                               str | None]:
    """The law without a threshold through the eroding points and its line to print (None,
    None: nothing erodes)."""
    fit = fit_proportional(*(np.array([p[k] for p in eroding]) for k in ("tau", "tau_se", "v",
                                                                         "v_se")))
    if fit is None:
        return None, None
    line = (f"without a threshold, v_er = k tau: k = {fit['k']:.3g} +- {fit['k_se']:.2g} "
            f"m^2 s/kg from {fit['n']} runs"
            + ("" if fit["chi2_dof"] is None else f" (chi^2 / dof = {fit['chi2_dof']:.2g})"))
    return fit, line


def _check_shared(runs: list[RunData]) -> None:
    first = runs[0]
    for run in runs[1:]:
        for section, key in SHARED:
            a = first.scene.get(section, {}).get(key)
            b = run.scene.get(section, {}).get(key)
            same = (math.isclose(a, b, rel_tol=1e-9) if isinstance(a, float)
                    and isinstance(b, float) else a == b)
            if not same:
                raise ValueError(
                    f"the runs of a ladder share their material and grid: [{section}] {key} "
                    f"is {a!r} in {first.run_dir} and {b!r} in {run.run_dir} (a ladder changes "
                    "the flow's velocity scale [units] velocity only)")


def ladder_law(run_dirs: list[str | Path], out_dir: str | Path | None = None) -> dict[str, Any]:
    """The ladder's law: each run's point, the fit, its determination, ``lines`` to print,
    ``ladder.json`` and ``ladder.png`` in ``out_dir`` (default: the runs' common folder's
    ``law_ladder/``)."""
    if out_dir is None:
        out_dir = Path(os.path.commonpath([Path(r).resolve() for r in run_dirs])) / "law_ladder"
    runs = [open_run(r) for r in run_dirs]
    try:
        _check_shared(runs)
        points = [erosion_point(run) for run in runs]
    finally:
        for run in runs:
            run.close()
    usable = [p for p in points if "skipped" not in p]
    eroding = [p for p in usable if p["eroding"]]
    fit = None
    if len(eroding) >= 2:
        fit = fit_ladder(*(np.array([p[k] for p in eroding]) for k in ("tau", "tau_se", "v",
                                                                       "v_se")))
    lines = [_point_line(p) for p in points]
    if fit is None:
        why = f"{len(eroding)} of {len(points)} runs erode: a line needs 2"
    else:
        why = determination(fit, "the eroding runs erode at every stress they")
        bounds = [p for p in usable if not p["eroding"]]
        fit["bounded_by"] = [p["run"] for p in bounds]
        above = [p for p in bounds if p["tau"] > fit["tau_c"] + 2 * math.hypot(
            fit["tau_c_se"], p["tau_se"])]
        if bounds:  # the onset's threshold: between the stress that held and the lowest
            # that started an erosion (the intact plate's, where the run has one)
            fit["threshold_between_Pa"] = [max(p["tau"] for p in bounds),
                                           min(p.get("tau_intact", p["tau"]) for p in eroding)]
        if above:
            clause = (f"{above[0]['run']} does not erode at tau = {above[0]['tau']:.3g} Pa, "
                      f"more than two standard errors above tau_c = {fit['tau_c']:.3g} Pa (the "
                      "rate is not a line down to the threshold, which lies between "
                      f"{fit['threshold_between_Pa'][0]:.3g} and "
                      f"{fit['threshold_between_Pa'][1]:.3g} Pa)")
            why = clause if why is None else f"{why}; {clause}"
        fit["determined"] = why is None
    values = "" if fit is None else (
        f"tau_c = {fit['tau_c']:.3g} +- {fit['tau_c_se']:.2g} Pa, k_d = {fit['k_d']:.3g} +- "
        f"{fit['k_d_se']:.2g} m^2 s/kg from {fit['n']} runs ("
        + ("2 points: the errors are the points' alone, the line's shape untested"
           if fit["chi2_dof"] is None else f"chi^2 / dof = {fit['chi2_dof']:.2g}") + "); ")
    thesis = (f"thesis: tau_c = {THESIS_TAU_C[0]} +- {THESIS_TAU_C[1]} Pa, k_d = "
              f"{THESIS_K_D[0]:.3g} +- {THESIS_K_D[1]:.2g}")
    if fit is not None and why is None:
        rt, rte = ratio_to(fit["tau_c"], fit["tau_c_se"], THESIS_TAU_C)
        rk, rke = ratio_to(fit["k_d"], fit["k_d_se"], THESIS_K_D)
        fit["ratio_to_thesis"] = {"tau_c": [rt, rte], "k_d": [rk, rke]}
        thesis += f"; ratios {rt:.3g} +- {rte:.2g} and {rk:.3g} +- {rke:.2g}"
    lines.append(f"ladder of {len(points)} runs: {values}"
                 + ("determined" if why is None else f"not determined: {why}")
                 + f" ({thesis})")
    proportional, line = _proportional_line(eroding)
    if line is not None:
        lines.append(line)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    record = {"what": "the erosion law of one material from runs at several flow speeds",
              "units": "tau: Pa, v: m/s, k_d: m^2 s/kg", "span": [SPAN_FROM, SPAN_TO],
              "points": points, "fit": fit, "determined": why is None, "why_not": why,
              "proportional": proportional,
              "lines": lines, "thesis": {"tau_c_Pa": list(THESIS_TAU_C),
                                         "k_d_m2s_per_kg": list(THESIS_K_D)}}
    record["figure"] = str(_plot(points, fit, proportional, out))
    record["json"] = str(out / "ladder.json")
    (out / "ladder.json").write_text(json.dumps(record, indent=1, default=float) + "\n")
    return record


def _point_line(p: dict[str, Any]) -> str:
    head = f"{p['run']} (U0 = {p['velocity_m_s']:g} m/s):"
    if "skipped" in p:
        return f"{head} {p['skipped']}"
    stress = f"tau = {p['tau']:.3g} +- {p['tau_se']:.2g} Pa"
    if not p["eroding"]:
        return (f"{head} {stress}, does not erode in {p['t_solid_last_s']:.3g} s (mean depth "
                f"{max(p['depth_last_m'], 0.0) * 1e3:.2g} mm, under {SPAN_FROM:.0%} of the plate)")
    onset = (f"; the intact plate's tau = {p['tau_intact']:.3g} +- {p['tau_intact_se']:.2g} "
             f"Pa, first detachment at {p['first_detachment_s']:.3g} s"
             if "tau_intact" in p else "")
    return (f"{head} {stress}, v_er = {p['v']:.3g} +- {p['v_se']:.2g} m/s over "
            f"{p['span_s'][0]:.3g}-{p['span_s'][1]:.3g} s (v_er / tau = "
            f"{p['rate_per_stress']:.3g} +- {p['rate_per_stress_se']:.2g}){onset}")


def _plot(points: list[dict[str, Any]], fit: dict[str, Any] | None,
          proportional: dict[str, Any] | None, out: Path) -> Path:
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.add_subplot()
    shown = [p for p in points if "skipped" not in p]
    labelled = False
    for p in shown:
        ax.errorbar(p["tau"], p["v"], xerr=2 * p["tau_se"], yerr=2 * p["v_se"],
                    fmt="o" if p["eroding"] else "s", mfc=None if p["eroding"] else "none",
                    color="C0", capsize=3)
        ax.annotate(f"U0 = {p['velocity_m_s']:g}", (p["tau"], p["v"]), fontsize=7,
                    xytext=(4, 4), textcoords="offset points")
        if p["eroding"] and "tau_intact" in p:  # the stress that started this erosion
            ax.plot([p["tau_intact"], p["tau"]], [p["v"], p["v"]], ":", color="0.5", lw=0.8)
            ax.plot(p["tau_intact"], p["v"], "D", color="0.5", mfc="none", ms=4,
                    label=None if labelled else "the intact plate's stress (the onset's)")
            labelled = True
    taus = [p["tau"] for p in shown] or [THESIS_TAU_C[0]]
    grid = np.linspace(0.0, max(max(taus) * 1.15, THESIS_TAU_C[0] * 1.5), 100)
    if fit is not None:
        ax.plot(grid, fit["k_d"] * np.clip(grid - fit["tau_c"], 0.0, None), "C0-",
                label=f"fit: tau_c = {fit['tau_c']:.3g} Pa, k_d = {fit['k_d']:.3g}")
    if proportional is not None:
        ax.plot(grid, proportional["k"] * grid, "C1-.", lw=1.0,
                label=f"without a threshold: k = {proportional['k']:.3g}")
    ax.plot(grid, THESIS_K_D[0] * np.clip(grid - THESIS_TAU_C[0], 0.0, None), "k--",
            label="thesis (5.12)")
    ax.set_xlabel("tau, the mean streamwise stress on the plate over its eroding span [Pa]")
    ax.set_ylabel("v_er, the fall of the plate's mean height [m/s]")
    ax.set_title("erosion law from a flow-speed ladder (error bars: 2 standard errors)",
                 fontsize=9)
    ax.legend(fontsize=7)
    return save(fig, out / "ladder.png")
