"""``erosim report``: run every analysis of a coupled run, write the PNGs, ``report.json`` and
``report.md`` (the thesis's chapter 5 as one page)."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np

from coupler import thesis

from .damage import (
    analyse_damage,
    plot_bonds,
    plot_damage_maps,
    plot_eroded,
    plot_first_particle,
)
from .data import RunData, open_run
from .erosion import (
    DEFAULT_SECTORS,
    THESIS_K_D,
    THESIS_TAU_C,
    Region,
    analyse_erosion,
    plot_erosion,
)
from .flow import analyse_flow, plot_flow, wall_stress_ratio
from .loads import analyse_loads, plot_loads

__all__ = ["JSON_NAME", "MARKDOWN_NAME", "make_report"]

JSON_NAME = "report.json"
MARKDOWN_NAME = "report.md"


def _clean(value: Any) -> Any:
    """JSON-ready: numpy scalars to Python, NaN/inf to None, private keys dropped."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items() if not str(k).startswith("_")}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def _fmt(value: Any, spec: str = ".3g") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, spec)


def _run_numbers(run: RunData) -> dict[str, Any]:
    coupled = np.flatnonzero(run.coupled)
    first = run.first_detachment
    out = {
        "run_dir": str(run.run_dir),
        "scene": run.scene["scene"]["name"],
        "windows": run.n_windows,
        "coupled_windows": int(coupled.size),
        "spinup_windows": int(run.n_windows - coupled.size),
        "t_solid_last_s": float(run.t_solid[-1]),
        "time_fluid_last_T0": float(run.scaling.time_to_fluid(run.time_s[-1])),
        "eroded_particles": int(run.eroded_count[-1]),
        "particles": len(run.reference),
        "free_particles": int((~run.anchored).sum()),
        "bonds_broken": int(run.bonds_broken[-1]),
        "first_detachment_t_solid_s": None if first is None else float(run.t_solid[first]),
    }
    if first is not None:
        reached = np.flatnonzero(run.eroded_count >= 1000)
        out["t_1000_eroded_after_first_s"] = (float(run.t_solid[reached[0]] - run.t_solid[first])
                                              if reached.size else None)
    first_break = np.flatnonzero(run.bonds_broken > 0)
    out["first_broken_bond_t_solid_s"] = (float(run.t_solid[first_break[0]])
                                          if first_break.size else None)
    return out


def make_report(run_dir: str | Path, out_dir: str | Path | None = None,
                regions: list[Region] | None = None,
                sectors: tuple[int, int] = DEFAULT_SECTORS,
                times: list[float] | None = None, quiet: bool = False) -> dict[str, Any]:
    """Analyse a coupled run and write the report.

    Parameters
    ----------
    run_dir : str or Path
        A coupled case folder written by ``erosim run`` (``history.h5``, ``erosim_case.json``,
        time folders); it may still be running.
    out_dir : str or Path, optional
        Where to write (default ``RUN_DIR/report``).
    regions : list of Region, optional
        Regions for the erosion law (L0 units); default: the one found to erode most evenly.
    sectors : (int, int)
        Sectors in x, y (clamped to the particle lattice).
    times : list of float, optional
        Times [s] since the solid started for the damage maps.
    quiet : bool
        No progress lines.

    Returns
    -------
    dict
        The JSON written to ``report.json``.
    """
    started = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "report"
    out.mkdir(parents=True, exist_ok=True)

    def say(text: str) -> None:
        if not quiet:
            print(f"[erosim report] {text} ({time.perf_counter() - started:.1f} s)", flush=True)

    run = open_run(run_dir)
    notes = list(run.notes)
    try:
        say(f"{run.run_dir}: {run.n_windows} windows, {int(run.coupled.sum())} coupled, "
            f"{int(run.eroded_count[-1])} eroded")
        figures: dict[str, Path | None] = {}
        flow = analyse_flow(run, notes)
        walls = wall_stress_ratio(run, notes)
        if flow is not None:
            figures.update({f"flow_{k}": v for k, v in plot_flow(flow, out).items()})
        say("flow")
        damage = analyse_damage(run, notes, times)
        figures["damage_maps"] = plot_damage_maps(run, damage, out)
        figures["damage_eroded"] = plot_eroded(run, out)
        figures["damage_first_particle"] = plot_first_particle(run, damage, out)
        figures["damage_bonds"] = plot_bonds(run, damage, out)
        say("damage")
        loads = analyse_loads(run, None if flow is None else flow.top_wall_samples, notes,
                              damage.surface_damage)
        figures["loads"] = plot_loads(loads, out)
        say("loads")
        erosion = analyse_erosion(run, notes, regions, sectors)
        rigid_tau = None if flow is None else flow.numbers["tau_w_Pa"]["rigid"]
        figures.update({f"erosion_{k}": v for k, v in
                        plot_erosion(run, erosion, damage.map_rows, out, rigid_tau).items()})
        say("erosion")
        report = {
            "run": _run_numbers(run),
            "flow": None if flow is None else flow.numbers,
            "wall_stress_ratio": walls,
            "loads": loads.numbers,
            "damage": damage.numbers,
            "erosion": erosion.numbers,
            "missing": notes,
            "figures": {k: v.name for k, v in figures.items() if v is not None},
        }
        report["report_seconds"] = time.perf_counter() - started
        report = _clean(report)
        (out / JSON_NAME).write_text(json.dumps(report, indent=2) + "\n")
        (out / MARKDOWN_NAME).write_text(markdown(report))
        say(f"wrote {out / MARKDOWN_NAME}, {out / JSON_NAME} and "
            f"{len(report['figures'])} figures")
    finally:
        run.close()
    return report


# ---------------------------------------------------------------------------- markdown

def markdown(r: dict[str, Any]) -> str:
    """The report page from the JSON: the run, its key numbers, then one section per analysis
    with its figures, and what the run lacked."""
    lines = _run_intro(r["run"]) + _key_numbers(r)
    for section in (_flow_section, _loads_section, _damage_section, _erosion_section):
        lines += section(r)
    return "\n".join(lines + _missing_section(r))


def _figures(figures: dict[str, str]) -> Callable[[str, str], list[str]]:
    """A figure's lines on the page (none for a figure the report did not draw)."""

    def figure(key: str, caption: str) -> list[str]:
        return [f"![{key}]({figures[key]})", "", caption, ""] if key in figures else []

    return figure


def _run_intro(run: dict[str, Any]) -> list[str]:
    """The page's title and the run in one paragraph."""
    return [f"# Erosion report: {run['scene']}", "",
             (f"Run `{run['run_dir']}`: {run['windows']} coupling windows in the history "
             f"({run['spinup_windows']} spin-up, {run['coupled_windows']} coupled; a run in "
             f"progress may have written more since), t = {_fmt(run['t_solid_last_s'], '.4g')} s "
             f"after the solid started, {run['eroded_particles']} of {run['free_particles']} "
             f"free particles eroded, {run['bonds_broken']} bonds broken. Times are counted "
             "from the start of the solid (the thesis's t = 0); lengths x, y in L0 (channel "
             "heights); stresses in Pa."), ""]


def _key_numbers(r: dict[str, Any]) -> list[str]:
    """The key numbers' table: this run against the thesis."""
    run, loads, dmg, ero = r["run"], r["loads"], r["damage"], r["erosion"]
    lines: list[str] = []
    lines += ["## Key numbers", "", "| quantity | this run | thesis |", "|---|---|---|"]
    walls = r.get("wall_stress_ratio")
    if walls:
        lines.append(f"| tau_w,elastic / tau_w,rigid: the plate's streamwise force over the top "
                     f"wall's stress G h - tau_plate per solver step, {walls['span']} "
                     f"({_fmt(walls['window_T0'][0], '.4g')}-{_fmt(walls['window_T0'][1], '.4g')}"
                     f" T0) | {_fmt(walls['ratio'], '.3f')} +- "
                     f"{_fmt(walls['standard_error'], '.3f')} | {thesis.STRESS_RATIO_BEFORE_RUPTURE} |")
        lines.append(f"| tau_w elastic / rigid [Pa] | {_fmt(walls['tau_plate_Pa'])} / "
                     f"{_fmt(walls['tau_top_Pa'])} | |")
    e = loads["elastic"]["tau_x"]
    if e:
        lines.append(f"| mean tau_x at the elastic wall (loads, nearly intact plate) [Pa] | "
                     f"{_fmt(e['mean'])} | |")
        lines.append(f"| fraction of negative tau_x at the elastic wall | "
                     f"{_fmt(e['fraction_negative'], '.2%')} | 'some' |")
    if loads.get("tau_x_p99.9_ratio_elastic_rigid") is not None:
        lines.append(f"| 99.9th percentile of tau_x, elastic / rigid | "
                     f"{_fmt(loads['tau_x_p99.9_ratio_elastic_rigid'], '.2f')} | about "
                     f"{thesis.PEAK_STRESS_RATIO:g} |")
    lines.append(f"| first broken bond / first detachment [s] | "
                 f"{_fmt(run['first_broken_bond_t_solid_s'], '.3g')} / "
                 f"{_fmt(run['first_detachment_t_solid_s'], '.3g')} | about "
                 f"{thesis.FIRST_BROKEN_BOND_S} / {thesis.FIRST_DETACHMENT_S} |")
    if "t_1000_eroded_after_first_s" in run:
        lines.append(f"| time from the first detachment to 1000 eroded [s] | "
                     f"{_fmt(run['t_1000_eroded_after_first_s'], '.3g')} | "
                     f"{thesis.DETACHMENT_TO_1000_ERODED_S} |")
    eb = dmg.get("early_bonds")
    if eb and "most_broken_xz_angle_deg" in eb:
        lines.append(f"| first broken bonds (x-z plane): most broken direction, broken "
                     f"per direction over the mean | {_fmt(eb['most_broken_xz_angle_deg'])}"
                     f" deg, {_fmt(eb['most_broken_over_mean_direction'], '.2f')} | "
                     "diagonal to the flow: shear fracture |")
    lines.append(f"| critical stretch s0 | {_fmt(dmg['critical_stretch_s0'], '.4f')} | "
                 f"{thesis.CRITICAL_STRETCH} |")
    lines.append(f"| shear strength tau* = E s0 / 3 [Pa] | {_fmt(dmg['shear_strength_Pa'], '.3f')}"
                 f" | {thesis.SHEAR_STRENGTH_PA} |")
    if eb:
        lines.append(f"| tau* from the broken bonds: E s_u / 3, G theta_u [Pa] | "
                     f"{_fmt(eb['shear_strength_from_median_stretch_Pa'], '.3f')}, "
                     f"{_fmt(eb['shear_strength_G_theta_Pa'], '.3f')} | |")
    for k, reg in enumerate(ero["regions"]):
        fit = reg.get("fit")
        if fit:
            lines.append(f"| region {k + 1} ({reg['source']}): tau_c [Pa] | "
                         f"{_fmt(fit['tau_c'])} +- {_fmt(fit['tau_c_se'], '.2g')} | "
                         f"{THESIS_TAU_C[0]} +- {THESIS_TAU_C[1]} |")
            lines.append(f"| region {k + 1}: k_d [m^2 s/kg]; k_er = rho_s k_d [s/m] | "
                         f"({_fmt(fit['k_d'])} +- {_fmt(fit['k_d_se'], '.2g')}); "
                         f"{_fmt(fit['k_er'])} | {THESIS_K_D[0]:.3g} +- {THESIS_K_D[1]:.3g} |")
    lines.append("")
    return lines


def _flow_section(r: dict[str, Any]) -> list[str]:
    """The flow's statistics and figures."""
    figure = _figures(r["figures"])
    lines: list[str] = []
    flow = r["flow"]
    lines += ["## Flow", ""]
    if flow:
        times = ", ".join(_fmt(t, ".4g") for t in flow["snapshot_times_s"])
        lines += [(f"{flow['n_snapshots']} flow snapshot(s) at t_fluid = {times} s"
                  f"{' (decomposed, reassembled)' if flow['snapshots_decomposed'] else ''}; "
                  f"{flow['snapshots_before_coupling']} of them before the solid started. "
                  f"Elastic wall at z = {_fmt(flow['elastic_wall_z_L0'], '.4g')} L0 (the plate's "
                  "top face, as the IBM benchmark), rigid wall at "
                  f"z = {_fmt(flow['rigid_wall_z_L0'], '.4g')} L0. tau_mu (2nd-order wall fit) "
                  f"elastic {_fmt(flow['tau_mu']['elastic'], '.4g')}, rigid "
                  f"{_fmt(flow['tau_mu']['rigid'], '.4g')}; tau_R at the elastic wall "
                  f"{_fmt(flow['tau_R']['elastic'], '.3g')} (rho_f U0^2 units); from the force "
                  f"on the plate {_fmt(flow['tau_w_elastic_from_force'], '.4g')}; from the mean "
                  f"pressure gradient (both walls) {_fmt(flow['tau_w_pressure_gradient'], '.4g')}. "
                  "The profiles' elastic over rigid tau_w (tau_mu + tau_R of these snapshots, "
                  "no error: the key numbers' ratio is the one with its standard error) "
                  f"{_fmt(flow['tau_w_ratio_elastic_rigid'], '.3f')}."),
                  ""]
        lines += figure("flow_mean_velocity", "Mean streamwise velocity against the distance from either "
               "wall (thesis 5.2), against the rigid-rigid MKM channel in bulk units.")
        lines += figure("flow_u_plus", "u+ against z+ at the elastic and the rigid wall with tau_w = "
               "tau_mu + tau_R (5.3-5.5), the law of the wall and MKM (thesis 5.3).")
        lines += figure("flow_shear_stress", "Viscous, Reynolds and total shear stress across the channel "
               "over the rigid wall's tau_w; the dotted line is the momentum balance between the "
               "two walls' stresses (thesis 5.4).")
        lines += figure("flow_rms", "rms velocity fluctuations in wall units from each wall, MKM dotted "
               "(thesis 5.5).")
    else:
        lines += ["No flow statistics (see Missing).", ""]
    return lines


def _loads_section(r: dict[str, Any]) -> list[str]:
    """The wall stresses' statistics and figure."""
    figure = _figures(r["figures"])
    lines: list[str] = []
    loads = r["loads"]
    lines += ["## Loads", ""]
    sp, sb = loads["elastic_span"], loads["elastic_before_detachment_span"]
    lines += [(f"Elastic wall: tau = b dx (5.7) of the intact top-layer particles, in the "
              f"windows where the {loads['elastic_windows']} (windows {sp['windows'][0]}-"
              f"{sp['windows'][1]}, t = {_fmt(sp['t_solid_s'][0])}-{_fmt(sp['t_solid_s'][1])} s) "
              f"and in the {loads['elastic_before_detachment_windows']} (windows "
              f"{sb['windows'][0]}-{sb['windows'][1]}); rigid wall: the top wall's nu dU/dn "
              "and p - <p> at every wall point of the flow snapshots."), ""]
    lines += figure("loads", "PDFs (top) and CDFs (bottom) of the wall stresses in x, y and normal (into "
           "the wall); dashed: means (thesis 5.6). The elastic wall's normal load has its plate "
           "mean removed by the coupler.")
    return lines


def _damage_section(r: dict[str, Any]) -> list[str]:
    """The solid's damage: figures and the early broken bonds."""
    figure = _figures(r["figures"])
    lines: list[str] = []
    dmg = r["damage"]
    eb = dmg.get("early_bonds")
    lines += ["## Solid damage", ""]
    lines += figure("damage_maps", "Damage of the highest intact particle of every column (top row) and "
           "an x-z section through the first detached particle (bottom row); grey: eroded "
           "(thesis 5.7, 5.10).")
    lines += figure("damage_eroded", "Eroded particles and broken bonds against time (thesis 5.11).")
    lines += figure("damage_first_particle", "Loads on the first particle to detach and its damage "
           "(thesis 5.8).")
    lines += figure("damage_bonds", "Left: relative positions of the broken bonds of top-layer particles "
           "in the x-z plane before the first detachment, at rest (o) and at breaking (x), seen "
           "from either end (thesis 5.9). Right: broken bonds per lattice direction against the "
           "bond's angle in the x-z plane.")
    if eb:
        lines += [(f"{eb['n']} early broken bonds ({eb['selection']}): median stretch at breaking "
                  f"{_fmt(eb['median_stretch'], '.4f')} = {_fmt(eb['median_stretch_over_s0'], '.2f')}"
                  f" s0, median angular deformation {_fmt(eb['median_angle_rad'], '.3f')} rad. "
                  f"Shear strength (5.8): tau* = E s0 / 3 = {_fmt(dmg['shear_strength_Pa'], '.3f')}"
                  f" Pa (the combination that gives the thesis's {thesis.SHEAR_STRENGTH_PA} Pa for "
                  "its material); "
                  f"from the measured median stretch {_fmt(eb['shear_strength_from_median_stretch_Pa'], '.3f')}"
                  f" Pa, G theta_u = {_fmt(eb['shear_strength_G_theta_Pa'], '.3f')} Pa."), ""]
    return lines


def _erosion_section(r: dict[str, Any]) -> list[str]:
    """Erosion by sectors and the law of each region."""
    figure = _figures(r["figures"])
    lines: list[str] = []
    ero = r["erosion"]
    lines += ["## Erosion", ""]
    lines += [(f"{ero['sectors'][0]} x {ero['sectors'][1]} sectors (asked "
              f"{ero['sectors_requested'][0]} x {ero['sectors_requested'][1]}, lattice "
              f"{ero['lattice'][0]} x {ero['lattice'][1]}); deepest sector "
              f"{_fmt(ero['max_depth_m'] * 1e3, '.3g')} mm of h_p = "
              f"{_fmt(ero['plate_height_m'] * 1e3, '.3g')} mm, mean depth "
              f"{_fmt(ero['mean_depth_m'] * 1e3, '.3g')} mm, {ero['eroded_sectors_last']} sectors "
              f"eroded. Regions in {ero['region_units']}."), ""]
    lines += figure("erosion_sectors", "Erosion depth per sector at the last window, with the regions "
           "of the erosion law (thesis 5.14, 5.16a).")
    lines += figure("erosion_stress_depth", "Sector mean stresses against the sector height at the "
           "damage-map times, and the load of each detaching particle against its height "
           "(thesis 5.15).")
    lines += figure("erosion_wall_shear", "Mean, minimum and maximum streamwise wall shear stress of the "
           "intact top layer against time, the total force on the plate over its area, and the "
           "rigid wall's tau_w (thesis 5.12).")
    lines += figure("erosion_regions", "Per region: mean, minimum and maximum sector height against time "
           "(thesis 5.16b); erosion velocity of each time bin against the region's mean wall "
           "shear stress with the fitted law v_er = k_d (tau - tau_c) and the thesis's "
           "(thesis 5.17).")
    for k, reg in enumerate(ero["regions"]):
        fit = reg.get("fit")
        text = (f"tau_c = {_fmt(fit['tau_c'])} +- {_fmt(fit['tau_c_se'], '.2g')} Pa, k_d = "
                f"{_fmt(fit['k_d'])} +- {_fmt(fit['k_d_se'], '.2g')} m^2 s/kg, k_er = "
                f"{_fmt(fit['k_er'])} s/m from {fit['n']} time bins (R^2 = "
                f"{_fmt(fit['r2'], '.2f')})") if fit else reg.get("skipped", "no fit")
        lines.append(f"- region {k + 1} ({reg['source']}, {reg['region']}, {reg['sectors']} "
                     f"sectors, depth {_fmt(reg.get('depth_last_m', 0) * 1e3, '.3g')} mm): "
                     f"{text}")
    lines.append("")
    return lines


def _missing_section(r: dict[str, Any]) -> list[str]:
    """What the run lacked, and where the numbers are."""
    lines: list[str] = []
    lines += ["## Missing or approximate", ""]
    lines += [f"- {n}" for n in r["missing"]] or ["- nothing"]
    lines += ["", (f"Written by `erosim report` in {_fmt(r['report_seconds'], '.1f')} s; numbers in "
              f"`{JSON_NAME}`."), ""]
    return lines
