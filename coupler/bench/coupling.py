"""Coupled charts: coupling window length and scheme against a window-of-1 reference (speed
and accuracy, and the window stability map), and the solid-to-fluid density ratio map with and
without the added-mass correction."""

from __future__ import annotations

import math
import shutil
import time
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from coupler.coupling import CoupledInstability, CoupledRun
from coupler.exchange.protocol import ProtocolError
from coupler.foam.case import write_case
from coupler.foam.run import FoamError, project_root

from ..scaling import Scaling
from ..scene import scene_from_dict
from . import charts
from .analysis import STABLE, growth_over_run, run_outcome

__all__ = ["density_ratio", "soft_plate", "stiff_plate", "surface_motion", "window_length"]

Say = Callable[[str], None]
SCENE = Path("workflows") / "scenes" / "coupled_laminar_shear.toml"
#: the soft plate's Phi2 = E / (rho_s U0^2): fundamental shear period 1/sqrt(0.4 Phi2) = 1.6 T0
#: = 17 windows of 5 steps, so that its motion within a window is inertia-dominated
SOFT_PHI2 = 1.0
SOFT_RE = 2000.0  # tau_w = 6/Re rho_f U0^2 small enough that u_static stays ~ dx at Phi3 = 20


class SolidInstability(RuntimeError):
    """The solid process stopped with its own InstabilityError (read from log.solid)."""


def _raw() -> dict[str, Any]:
    return tomllib.loads((project_root() / SCENE).read_text())


STABILITY_END = 20.0
"""T0 of a stability-map run: long enough for every verdict (the slowest detected failure of the
full maps stops at window 73, t ~ 7 T0); the quick bench only has fewer points."""


def stiff_plate(end_time: float) -> dict[str, Any]:
    """coupled_laminar_shear.toml as it is (stiff, background-damped: quasi-static)."""
    raw = _raw()
    raw["time"]["end_time"] = end_time
    raw["coupling"]["checkpoint_every"] = 10**6
    return raw


def soft_plate(end_time: float, density_ratio: float = 1.0, added_mass: float = 4.0
               ) -> dict[str, Any]:
    """The same channel with a soft, undamped plate: rho_s = rho_f / ratio, E = Phi2 rho_s U0^2,
    no damping; laminar Re 2000 (stable laminar Poiseuille flow, small loads)."""
    raw = stiff_plate(end_time)
    scaling = Scaling.from_units(raw["units"])
    rho_s = scaling.fluid_density / density_ratio
    raw["flow"]["reynolds_bulk"] = SOFT_RE
    raw["solid"].update(density=rho_s, youngs_modulus=SOFT_PHI2 * scaling.inertial_stress(rho_s),
                        damping=0.0, background_damping=0.0)
    raw["coupling"]["added_mass"] = added_mass
    return raw


def static_displacement(raw: dict[str, Any]) -> float:
    """tau_w h_p / G [m] with the Poiseuille wall stress 6/Re rho_f U0^2 (PMB: nu = 1/4)."""
    scaling = Scaling.from_units(raw["units"])
    tau = 6.0 / raw["flow"]["reynolds_bulk"] * scaling.stress
    g = raw["solid"]["youngs_modulus"] / 2.5
    return float(tau * scaling.position_to_solid(raw["plate"]["height"]) / g)


def coupled_run(raw: dict[str, Any], case: Path) -> dict[str, Any]:
    """Run a coupled case; its history, wall time and cost (2 cores: fluid rank + solid)."""
    shutil.rmtree(case, ignore_errors=True)
    write_case(scene_from_dict(raw), case)
    t0 = time.perf_counter()
    try:
        summary = CoupledRun(case, stream=None).run()
    except ProtocolError as exc:
        log = case / "log.solid"
        if log.exists() and "InstabilityError" in log.read_text(errors="replace"):
            raise SolidInstability(f"the solid process stopped: {exc}") from None
        raise
    wall = time.perf_counter() - t0
    with h5py.File(case / "history.h5") as h:
        times = h["windows/time"][:]
        durations = h["windows/duration"][:]
        force = h["windows/force"][:, 0]
        surface = h["surface_displacement"][:]
        coupled = h["windows/coupled"][:].astype(bool)
    return {"wall_s": wall, "windows": summary.windows, "ended_by": summary.ended_by,
            "cost": wall * 2 / float(raw["time"]["end_time"]),
            "time": times, "duration": durations, "force_x": force,
            "top_x": surface[:, :, 0].mean(axis=1), "max_abs_displacement":
            float(np.abs(surface).max()) if surface.size else 0.0,
            "oscillation_growth": growth_over_run(surface_motion(surface[coupled]))}


def surface_motion(surface: np.ndarray) -> np.ndarray:
    """The largest displacement change of a top-layer particle in each window [m], from the
    windows' (window, particle, 3) displacements (the first from rest): the amplitude of the
    plate's motion window by window, of the slow shear mode and of any lattice-scale one. It
    starts at the first window in which the plate moved (the parallel-explicit scheme's first
    coupled window gives the solid no load yet)."""
    if not len(surface):
        return np.zeros(0)
    step = np.diff(surface, axis=0, prepend=np.zeros_like(surface[:1]))
    motion = np.abs(step).max(axis=(1, 2))
    moved = np.flatnonzero(motion > 0.0)
    return motion[moved[0]:] if len(moved) else motion


def _compare(run: dict[str, Any], ref: dict[str, Any]) -> dict[str, float]:
    """Max differences from the reference over the run: the top layer's mean x-displacement at
    the window ends, and the window-mean force averaged over the same interval."""
    d_ref = np.interp(run["time"], ref["time"], ref["top_x"])
    e_disp = float(np.abs(run["top_x"] - d_ref).max() / np.abs(ref["top_x"]).max())
    impulse = np.concatenate([[0.0], np.cumsum(ref["force_x"] * ref["duration"])])
    t_ref = np.concatenate([[ref["time"][0] - ref["duration"][0]], ref["time"]])
    start = run["time"] - run["duration"]
    f_ref = (np.interp(run["time"], t_ref, impulse) - np.interp(start, t_ref, impulse)) / \
        run["duration"]
    e_load = float(np.abs(run["force_x"] - f_ref).max() / np.abs(ref["force_x"]).max())
    return {"error_displacement": e_disp, "error_load": e_load}


#: the independent verdict of the coupled maps (the coupler's checks are not asked): stable
#: when the top layer's displacement stays below DISPLACEMENT_LIMIT x the static one (an
#: undamped plate overshoots to 2x) and its motion per window over the last quarter of the
#: coupled windows is at most MOTION_GROWTH x that over the first quarter (which holds the
#: release). Measured: 0.57 to 1.15 on the window map's stable soft plates, below 1e-7 on the
#: stiff ones; 12 on the one soft plate that failed without a stop before the growth watch
DISPLACEMENT_LIMIT = 10.0
MOTION_GROWTH = 3.0


def _bounded(raw: dict[str, Any]) -> Callable[[dict[str, Any]], str | None]:
    limit = DISPLACEMENT_LIMIT * static_displacement(raw)

    def check(m: dict[str, Any]) -> str | None:
        d, growth = m["max_abs_displacement"], m["oscillation_growth"]
        if not math.isfinite(d) or d > limit:
            return (f"displacement {d:.3g} m > {DISPLACEMENT_LIMIT:g} x the static "
                    f"{limit / DISPLACEMENT_LIMIT:.3g} m, no stop")
        if not math.isfinite(growth) or growth > MOTION_GROWTH:
            return (f"the plate's motion per window grew {growth:.3g}x from the first to the "
                    "last quarter of the run, no stop")
        return None
    return check


DETECTED_ERRORS = (CoupledInstability, FoamError, SolidInstability)


def window_length(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """Window length (fluid steps) and scheme against a window-of-1 serial-explicit reference,
    for the stiff damped scene and a soft undamped plate; every run is also a point of the
    window stability map."""
    windows = (1, 5, 20, 50) if quick else (1, 2, 5, 10, 20, 50, 100)
    end = 4.0 if quick else 20.0
    # The soft plate is a stability map: its verdict needs the whole run (a growing plate cut
    # at 4 T0 is neither failed nor stable; the growth watch stops these by window 45), so it
    # runs STABILITY_END even in the quick bench. The stiff plate measures accuracy only.
    plates = (("stiff, damped (scene)", stiff_plate(end)),
              ("soft, undamped (rho_f/rho_s = 1, C_a = 4)", soft_plate(STABILITY_END)))
    ends = {name: float(raw["time"]["end_time"]) for name, raw in plates}
    points, speed = [], []
    for plate, base in plates:
        ref = None
        for scheme in ("serial-explicit", "parallel-explicit"):
            for w in windows:
                raw = {k: dict(v) for k, v in base.items()}
                raw["coupling"] = {**raw["coupling"], "window_steps": w, "scheme": scheme}
                case = work / f"window_{len(points)}"
                result: dict[str, Any] = {}

                def run(raw=raw, case=case, result=result) -> dict[str, Any]:
                    result.update(coupled_run(raw, case))
                    return result

                o = run_outcome(run, DETECTED_ERRORS, _bounded(raw))
                point = {"plate": plate, "scheme": scheme, "window_steps": w,
                         "row": f"{plate}\n{scheme}", **o.as_dict()}
                point["metrics"] = {k: v for k, v in result.items()
                                    if not isinstance(v, np.ndarray)}
                points.append(point)
                if o.status == STABLE and scheme == "serial-explicit" and w == 1:
                    ref = result
                if o.status == STABLE and ref is not None:
                    err = _compare(result, ref)
                    speed.append({"plate": plate, "scheme": scheme, "window_steps": w,
                                  "series": f"{plate.split(',')[0]}, {scheme}",
                                  "label": f"{w}", "cost": result["cost"], **err})
                    point["metrics"].update(err)
                say(f"window: {plate}, {scheme}, {w} steps: {o.status}"
                    + (f", displacement error {point['metrics']['error_displacement']:.2e}, "
                       f"load error {point['metrics']['error_load']:.2e}, "
                       f"{result['cost']:.3g} core-s per T0"
                       if "error_displacement" in point["metrics"] else
                       f" ({o.error or o.reason})" if o.status != STABLE else ""))
    fig, axes = charts.figure(2, nrows=2)
    plate_names = [name for name, _ in plates]
    for row, plate in enumerate(plate_names):
        pts = [p for p in speed if p["plate"] == plate and p["window_steps"] > 1]
        for col, (key, name) in enumerate((
                ("error_displacement", "max |u_top - u_top,ref| / max |u_top,ref|"),
                ("error_load", "max |F_x - F_x,ref| / max |F_x,ref|"))):
            ax = axes[2 * row + col]
            if not pts:
                ax.set_axis_off()
                continue
            charts.pareto_chart(ax, [dict(p, error=p[key], series=p["scheme"]) for p in pts],
                                "series", "label",
                                "cost [core-s per T0] (2 cores: fluid rank + solid)", name,
                                f"{plate} plate, t = {ends[plate]:g} T0\nwindow (labels: "
                                "fluid steps) against a window of 1 step, serial-explicit")
    charts.save(fig, out / "speed_window.png")
    fig, (ax,) = charts.figure(height=3.4, width=9.0)
    charts.stability_chart(ax, points, "window_steps", "row", "coupling window [fluid steps]",
                           "", "coupling window length and scheme, t = "
                           f"{end:g} T0 (stiff), {STABILITY_END:g} T0 (soft)")
    charts.save(fig, out / "stability_window.png")
    return {"case": f"coupled_laminar_shear.toml (stiff) and its soft, undamped plate "
            f"(Phi2 = {SOFT_PHI2}, Re {SOFT_RE:g}), t = {end:g} T0 (stiff), {STABILITY_END:g} T0 "
            "(soft)", "points": points,
            "speed": speed}


def density_ratio(out: Path, quick: bool, say: Say, work: Path) -> dict[str, Any]:
    """Stability against rho_f / rho_s for added-mass coefficients C_a (soft undamped plate)."""
    ratios = (0.1, 0.3, 1.0, 2.0, 5.0, 20.0) if quick else \
        (0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0)
    coefficients = (0.0, 4.0, 8.0) if quick else (0.0, 1.0, 2.0, 4.0, 8.0)
    end = STABILITY_END  # a verdict needs the whole run, also in the quick bench
    points = []
    stiff = "C_a = 0, stiff damped\nplate (scene)"
    rows = [(f"C_a = {ca:g}", ca) for ca in coefficients] + [(stiff, 0.0)]
    for row, ca in rows:
        for ratio in ratios:
            if row == stiff:  # the scene's plate, only its density changed
                raw = stiff_plate(end)
                raw["solid"]["density"] = raw["units"]["fluid_density"] / ratio
                raw["coupling"]["added_mass"] = 0.0
            else:
                raw = soft_plate(end, ratio, ca)
            case = work / f"density_{len(points)}"
            o = run_outcome(lambda raw=raw, case=case: {
                k: v for k, v in coupled_run(raw, case).items() if not isinstance(v, np.ndarray)},
                DETECTED_ERRORS, _bounded(raw))
            window = _failed_window(o.error)
            points.append({"density_ratio": ratio, "added_mass": ca, "row": row,
                           "failed_at_window": window, **o.as_dict()})
            say(f"density: rho_f/rho_s = {ratio:g}, {row.replace(chr(10), ' ')}: {o.status}"
                + (f" at window {window}" if window is not None else ""))
    fig, (ax,) = charts.figure(height=3.6, width=7.5)
    charts.stability_chart(ax, points, "density_ratio", "row",
                           "density ratio rho_f / rho_s [-]", "added-mass coefficient",
                           f"explicit coupling against the density ratio: soft undamped plate "
                           f"(Phi2 = {SOFT_PHI2:g}),\n5-step windows, serial-explicit, "
                           f"t = {end:g} T0 ({int(end / 0.094)} windows)")
    for p in points:
        if p["failed_at_window"] is not None:
            ax.annotate(f"w{p['failed_at_window']}", (p["density_ratio"],
                        [r for r, _ in rows].index(p["row"])),
                        fontsize=7, xytext=(4, -10), textcoords="offset points")
    charts.save(fig, out / "stability_density.png")
    return {"case": f"soft undamped plate: rho_s = rho_f / ratio, E = {SOFT_PHI2} rho_s U0^2, "
            f"c = c_b = 0, Re {SOFT_RE:g} laminar, 5-step windows, serial-explicit, "
            f"t = {end:g} T0; "
            "labels w<N>: the window at which the coupler stopped; last row: "
            "coupled_laminar_shear.toml's stiff plate (E = 30 Pa, c_b = 5e4) at C_a = 0",
            "points": points}


def _failed_window(error: str) -> int | None:
    import re

    m = re.search(r"window (\d+)", error or "")
    return int(m.group(1)) if m else None
