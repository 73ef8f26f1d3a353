"""docs/results.md's tables, made from their records in benchmarks/results/*.json.

The page's prose is written by hand. A table that a record holds is a block of the page between
``<!-- results: NAME -->`` and ``<!-- /results -->``; this script writes each block from its
record (:data:`BLOCKS`: the JSON file and the function that renders it), the table followed by
the command that wrote the record, so a number on the page is the one in its JSON. A test
(tests/benchmarks/test_results_page.py) fails when a block differs from its record.

Usage::

    python benchmarks/results_page.py           # rewrite the page's blocks
    python benchmarks/results_page.py --check   # exit status 1 if a block is out of date
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

PAGE = ROOT / "docs" / "results.md"
RESULTS = ROOT / "benchmarks" / "results"
BLOCK = re.compile(r"(<!-- results: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /results -->)",
                   re.DOTALL)


def _named(records: list[dict], name: str) -> dict:
    for record in records:
        if record.get("name") == name:
            return record
    raise KeyError(f"no record named {name!r} (there are {[r.get('name') for r in records]})")


def _written_by(command: str) -> str:
    return f"Written by `{command}`."


def ladder(name: str) -> Callable[[dict], str]:
    """A flow-speed ladder of ``erosion_law.json`` (``ladders``): its runs as a table."""
    def render(data: dict) -> str:
        from erosion_study import ladder_table

        record = _named(data["ladders"], name)
        return f"{ladder_table(record)}\n\n{_written_by(record['command'])}"

    return render


def wall_reference(name: str) -> Callable[[dict], str]:
    """A comparison of ``wall_reference.json``: each run's G with its statistics and cost, and
    the ratio."""
    def render(data: dict) -> str:
        record = data["records"][name]
        header = ("| run | span [T0] | G | sd / G | integral time [T0] | standard error | "
                  "core-hours |")
        rows = [header, "|---|---|---|---|---|---|---|"]
        for key, label in (("immersed", "two immersed plates"),
                           ("body_fitted", "body-fitted walls")):
            r = record["runs"][key]
            rows.append(f"| {label} (`{Path(r['scene']).name}`) | {r['span'][0]:.0f}-"
                        f"{r['span'][1]:.0f} | {r['mean']:.5g} | {r['sd'] / r['mean']:.1%} | "
                        f"{r['integral_time']:.2f} | {r['relative_error']:.2%} | "
                        f"{r['core_hours']:.2f} |")
        rows.append(f"| **ratio** | | **{record['ratio']:.4f} +- {record['standard_error']:.4f}**"
                    f" | | | {record['standard_error'] / record['ratio']:.2%} | |")
        commands = [record["runs"][k]["command"] for k in ("immersed", "body_fitted")]
        text = "\n".join(rows)
        layers = record.get("interior_layers")
        if layers:
            text += ("\n\nInside the plates, the plane-mean u / U_b of each cell layer from the "
                     f"faces down ({len(layers['times'])} written times): " + ", ".join(
                         f"{m:+.4f} +- {e:.4f}" for m, e in zip(layers["mean"],
                                                                 layers["standard_error"])))
        runs = "; ".join(f"`{c}`" for c in commands)
        command = record.get("command") or (  # the first records named no command
            f"python benchmarks/wall_reference.py compare {record['runs']['immersed']['case']} "
            f"{record['runs']['body_fitted']['case']} --from {record['from_T0']:g} --name {name}")
        return f"{text}\n\nThe runs: {runs}. " + _written_by(command)

    return render


def wall_ratios(names: tuple[str, ...]) -> Callable[[dict], str]:
    """Several comparisons of ``wall_reference.json`` in one table: each immersed run's G over
    its reference's, with the spans and the command of each record."""
    def render(data: dict) -> str:
        rows = [("| immersed walls | span [T0] | reference | span [T0] | G ratio | from 1 "
                 "[standard errors] |"), "|---|---|---|---|---|---|"]
        commands = []
        for name in names:
            record = data["records"][name]
            a, b = record["runs"]["immersed"], record["runs"]["body_fitted"]
            rows.append(f"| `{Path(a['scene']).name}` | {a['span'][0]:.0f}-{a['span'][1]:.0f} | "
                        f"`{Path(b['scene']).name}` | {b['span'][0]:.0f}-{b['span'][1]:.0f} | "
                        f"{record['ratio']:.3f} +- {record['standard_error']:.3f} | "
                        f"{(record['ratio'] - 1) / record['standard_error']:+.1f} |")
            commands.append(f"`{record['command']}`")
        return "\n".join(rows) + "\n\nWritten by " + "; ".join(commands) + "."

    return render


def body_fitted_grids(name: str) -> Callable[[dict], str]:
    """Body-fitted channels of one fluid on several grids (``wall_reference.json``,
    ``body_fitted``): each G against the resolved wall's."""
    def render(data: dict) -> str:
        record = data["body_fitted"][name]
        dns = record["dns"]
        rows = [("| run | wall cell [wall units] | span [T0] | G | standard error | "
                 "G / resolved wall's | core-hours |"), "|---|---|---|---|---|---|---|"]
        for r in record["runs"]:
            rows.append(f"| `{Path(r['scene']).name}` | {r['wall_cell_plus']:.1f} | "
                        f"{r['span'][0]:.0f}-{r['span'][1]:.0f} | {r['mean']:.5g} | "
                        f"{r['relative_error']:.2%} | {r['over_dns']:.3f} | "
                        f"{r['core_hours']:.2f} |")
        anchor = dns["anchor"]
        text = "\n".join(rows) + (
            f"\n\nThe resolved wall: Re_tau {dns['re_tau']:.1f} at Re_b "
            f"{dns['reynolds_bulk']:g}, G = {dns['G']:.5g}, from Moser, Kim & Mansour's Re_tau "
            f"{anchor['re_tau']:g} at the Re_b {anchor['reynolds_bulk']:.0f} of their mean "
            f"profile scaled as Re_b^0.88 (Pope's fit gives Re_tau {dns['pope_fit_re_tau']:.1f}).")
        runs = "; ".join(f"`{r['command']}`" for r in record["runs"])
        return f"{text}\n\nThe runs: {runs}. " + _written_by(record["command"])

    return render


#: the forcings of the plate at rest on 40 cells (ibm.json keys) and their columns' labels
AT_REST_40 = (("top_layer", "top layer (the coupled scenes')"),
              ("top_layer_long", "top layer, 2nd run"), ("every_layer", "every layer"),
              ("held_interior_2", "held interior from 2"),
              ("held_interior_3", "held interior from 3"),
              ("held_interior_2_tangential", "from 2, tangential only"),
              ("slip_base", "top layer, slip base"))


def wall_at_rest(forcings: tuple[tuple[str, str], ...], cells: int) -> Callable[[dict], str]:
    """The plate at rest under its flow, one column per forcing (``ibm.json``,
    ``budget_thesis_lattice_<KEY>_at_rest_<cells>``): the stress ratios per step and at the
    written times, the bottom wall's share, the interior's flow per layer."""
    def render(data: dict) -> str:
        runs = [data[f"budget_thesis_lattice_{key}_at_rest_{cells}"] for key, _ in forcings]

        def row(label: str, cell: Callable[[dict], str]) -> str:
            return f"| {label} | " + " | ".join(cell(r) for r in runs) + " |"

        def share(r: dict) -> str:
            return ("0 (no shear)" if abs(r["bottom_share"]) < 1e-9
                    else f"{100 * r['bottom_share']:+.2g} %")

        lines = ["| quantity | " + " | ".join(label for _, label in forcings) + " |",
                 "|---|" + "---|" * len(forcings),
                 row("span averaged [T0]", lambda r: f"{r['averaged_from']:g}-"
                     f"{r['stress_ratio']['window'][1]:.3g}"),
                 row("plate / top wall, per step (G h - tau_plate for the top wall, so the "
                     "bottom wall counted with it)", lambda r: f"{r['stress_ratio']['ratio']:.3f}"
                     f" +- {r['stress_ratio']['standard_error']:.3f}"),
                 row("plate / top wall, written times", lambda r:
                     f"{r['snapshot_plate_over_top']:.3f} +- {r['snapshot_plate_over_top_se']:.3f}"
                     f" ({r['snapshots']})"),
                 row("lower boundary (plate + bottom wall) / top wall, written times", lambda r:
                     f"{r['snapshot_lower_over_top']:.3f} +- "
                     f"{r['snapshot_lower_over_top_se']:.3f}"),
                 row("bottom wall's share of the lower boundary's stress", share),
                 row("plane-mean u in the plate's cell layers, bottom first (the top one holds "
                     "the surface markers) [U_b]", lambda r: ", ".join(
                         f"{u:.3f}" for u in r["interior_u_per_layer_bottom_first"]))]
        keys = ", ".join(f"`{key}`" for key, _ in forcings)
        return ("\n".join(lines) + f"\n\nKeys {keys} (`budget_thesis_lattice_<KEY>_at_rest_"
                f"{cells}`); the interior velocities' errors are "
                f"{min(min(r['interior_u_se']) for r in runs):.0e} to "
                f"{max(max(r['interior_u_se']) for r in runs):.0e} U_b. "
                + 'Written by `python benchmarks/bench_ibm.py --parts "" --budget CASE '
                '--average-from T --budget-name KEY`, one per column.')

    return render


def ibm_grids(data: dict) -> str:
    """The rigid plate's stress over the same run's top wall on 40, 56 and 64 cells, and the
    rigid channel's own two walls (``ibm.json``, ``turbulent``, ``turbulent_56``,
    ``turbulent_64``, ``rigid_control``)."""
    lines = [("| cells per height | dx+ | averaged over | tau_plate | tau_top | ratio +- "
              "standard error | integral time | u+ max deviation, z+ <= 30: laminar / thesis / "
              "fitted origin |"), "|---|---|---|---|---|---|---|---|"]
    for key in ("turbulent", "turbulent_56", "turbulent_64"):
        r = data[key]
        ratio = r["ratio_statistics"]
        n = r["cells_per_height"]
        dx_plus = math.sqrt(r["tau_w_top_from_balance"]) / n * r["statistics"]["reynolds_bulk"]
        deviations = " / ".join(f"{100 * r[k]['max_abs_deviation']:.2g} %" for k in (
            "u_plus_ibm_vs_top", "u_plus_thesis_origin", "u_plus_virtual_origin"))
        lines.append(f"| {n} | {dx_plus:.1f} | t = {ratio['window'][0]:.0f}-"
                     f"{ratio['window'][1]:.0f} | {r['tau_w_ibm_from_force']:.3e} | "
                     f"{r['tau_w_top_from_balance']:.3e} | {r['ibm_over_top_wall']:.3f} +- "
                     f"{ratio['standard_error']:.3f} | {ratio['integral_time']:.1f} | "
                     f"{deviations} |")
    c = data["rigid_control"]
    lines.append(f"| control: the two rigid walls of the rigid channel (40 cells, snapshots) | "
                 f"| t = {c['window'][0]:.0f}-{c['window'][1]:.0f} | | | "
                 f"{c['ratio_bottom_over_top']:.3f} +- {c['standard_error']:.3f} (bottom / top) "
                 f"| {c['integral_time']:.1f} | |")
    return "\n".join(lines) + (
        '\n\nWritten by `python benchmarks/bench_ibm.py --parts "" --turbulent --cells-per-height '
        "N --run-dir runs/ibm_re4500_N --end-time T --average-from T0`, one per grid.")


#: the interface offsets of the rigid plate on 40 cells (ibm.json keys) and their rows' labels
OFFSETS_40 = (("turbulent_offset_0", "0"), ("turbulent_offset_-0.25", "-0.25"),
              ("turbulent_offset_-0.5", "-0.5 (the markers on the plate's top face)"),
              ("turbulent_offset_0_co_0.25", ("0, Courant number 0.25 (`--max-courant 0.25`, "
                                              "key `turbulent_offset_0_co_0.25`)")))


def interface_offsets(data: dict) -> str:
    """The rigid plate's stress over the top wall's per interface offset (``ibm.json``,
    ``turbulent_offset_*``)."""
    lines = ["| offset | tau_plate | tau_top | ratio +- standard error | integral time |",
             "|---|---|---|---|---|"]
    for key, label in OFFSETS_40:
        r = data[key]
        ratio = r["ratio_statistics"]
        lines.append(f"| {label} | {r['tau_w_ibm_from_force']:.3e} | "
                     f"{r['tau_w_top_from_balance']:.3e} | {r['ibm_over_top_wall']:.3f} +- "
                     f"{ratio['standard_error']:.3f} | {ratio['integral_time']:.1f} |")
    return "\n".join(lines) + "\n\n" + _written_by(
        'python benchmarks/bench_ibm.py --parts "" --turbulent --interface-offset O '
        "--end-time 60 --average-from 15 --run-dir runs/ibm_turb_oO")


def creep_sweep(damping: float, spacing_m: float) -> Callable[[dict], str]:
    """The plate alone under a steady stress (``creep_erosion.json``): the cases of one damping
    and lattice as columns of stress; the stresses that broke nothing in a case's time as one
    column."""
    def render(data: dict) -> str:
        cases = [c for c in data["cases"] if math.isclose(c["damping"], damping)
                 and math.isclose(c["spacing_m"], spacing_m)]
        intact = [c for c in cases if c["first_broken_bond_s"] is None]
        broken = [c for c in cases if c["first_broken_bond_s"] is not None]
        heads, bond, layer, v, ratio = [], [], [], [], []
        if intact:
            low, high = intact[0]["tau_Pa"], intact[-1]["tau_Pa"]
            heads.append(f"{low:g}-{high:g}" if low != high else f"{low:g}")
            bond.append(f"none in {max(c['t_max_s'] for c in intact):g} s")
            layer.append("-")
            v.append("0")
            ratio.append("-")
        for c in broken:
            heads.append(f"{c['tau_Pa']:g}")
            bond.append(f"{c['first_broken_bond_s']:.2f}")
            layer.append(f"{c['layer_gone_s'][0]:.3g}" if c["layer_gone_s"] else "-")
            v.append(f"{c['v_m_s'] * 1e4:.2f}" if "v_m_s" in c else "-")
            ratio.append(f"{c['v_over_tau'] * 1e4:.2f}" if "v_over_tau" in c else "-")
        rows = ["| tau [Pa] | " + " | ".join(heads) + " |", "|---|" + "---|" * len(heads),
                "| first bond [s] | " + " | ".join(bond) + " |",
                "| first layer gone [s] | " + " | ".join(layer) + " |",
                "| v [1e-4 m/s] | " + " | ".join(v) + " |",
                "| v / tau [1e-4 m^2 s/kg] | " + " | ".join(ratio) + " |"]
        return "\n".join(rows) + f"\n\n{_written_by(data['command'])}"

    return render


def quasi_static_solvers(data: dict) -> str:
    """The linear solves of the quasi-static plate (``quasi_static_solvers.json``): each
    solver's iterations, wall time and residual from zero and warm."""
    rows = ["| solver | loads | iterations | wall [s] | residual |", "|---|---|---|---|---|"]
    for name, solver in data["solvers"].items():
        for run in solver["runs"]:
            rows.append(f"| {name} | {run['case']} | {run['iterations']} | "
                        f"{run['wall_s']:.2f} | {run['residual']:.1e} |")
    return "\n".join(rows) + f"\n\n{_written_by(data['command'])}"


def damping_regimes(data: dict) -> str:
    """The damping's regimes side by side (``erosion_regimes.json``), as the script prints
    them."""
    from erosion_regimes import table

    return f"{table(data)}\n\n{_written_by(data['command'])}"


def multidirect(data: dict) -> str:
    """The no-slip residual and cost per multidirect iteration count (``ibm.json``,
    ``multidirect``)."""
    part = data["multidirect"]
    rows = part["rows"]
    lines = ["| N_s | " + " | ".join(str(r["iterations"]) for r in rows) + " |",
             "|---|" + "---|" * len(rows),
             "| residual / U_b | " + " | ".join(f"{r['residual']:.1e}" for r in rows) + " |",
             "| force on the plate | " + " | ".join(f"{r['force_x']:.5f}" for r in rows) + " |",
             f"| CPU per step ({part['scene']}) | "
             + " | ".join(f"{1e3 * r['cpu_s_per_step']:.1f} ms" for r in rows) + " |"]
    return "\n".join(lines) + "\n\n" + _written_by("python benchmarks/bench_ibm.py --parts "
                                                    "multidirect")


#: the configurations of ``cost.json`` and their rows' labels
COST_CONFIGURATIONS = (("bare", "bare"), ("option_file", "option, markers from a file"),
                       ("at_rest", "coupled spin-up, markers at rest"),
                       ("serial", "serial-explicit"), ("parallel", "parallel-explicit"))


def coupled_cost(mesh: str, per_round: bool) -> Callable[[dict], str]:
    """A coupled step's cost against a bare one on one mesh of ``cost.json`` (``meshes.<mesh>``):
    per configuration the median core-us per cell-step, the ratio to bare (each round's, or
    the median) and the coupled window's split."""
    def render(data: dict) -> str:
        m = data["meshes"][mesh]
        configurations = m["configurations"]
        steps = next(c["rounds"][0]["window_steps"] for c in configurations.values()
                     if "window_split_s" in c)
        if per_round:
            head = ("core-us per cell-step (median) | x bare, rounds "
                    + " / ".join(str(i + 1) for i in range(m["rounds"])))
        else:
            head = "core-us per cell-step | x bare"
        rows = [(f"| configuration | {head} | window split [ms per {steps}-step window]: "
                 "solver / forcing / predictor / exchange / waiting / solid / coupler |"),
                "|---|---|---|---|"]
        for key, label in COST_CONFIGURATIONS:
            c = configurations[key]
            if key == "bare":
                ratio = "1"
            elif per_round:
                ratio = " / ".join(f"{r['ratio_to_bare']:.2f}" for r in c["rounds"])
            else:
                ratio = f"{c['ratio_to_bare']:.2f}"
            split = c.get("window_split_s")
            parts = " / ".join(f"{1e3 * split[k]:.1f}" for k in (
                "fluid_solver", "option_forcing", "option_predictor", "exchange", "waiting",
                "solid", "coupler")) if split else "-"
            rows.append(f"| {label} | {c['core_us_per_cell_step']:.2f} | {ratio} | {parts} |")
        command = m.get("measured_by", {}).get("command", data["command"])
        return "\n".join(rows) + f"\n\n{_written_by(command)}"

    return render


def _short(x: float) -> str:
    """Two significant digits, the exponent without its padding: 2.6e-8, 4.3e-2, 0.25, 2.5."""
    if x == 0 or 0.1 <= abs(x) < 1000:
        return f"{x:.2g}"
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


#: the settings of ``solver_settings.json`` (``settings``), their rows' labels and what the row
#: adds to its accuracy and its iterations
SOLVER_SETTINGS = (
    ("before", ("earlier: pFinal relTol 0, U 1e-9, a residual check per sweep, corrected "
                "Laplacians"), "", ""),
    ("u_tol_1e-6", "U to 1e-6", "", ""),
    ("p_final_reltol_0.05", "last pressure corrector to relTol 0.05", "", ""),
    ("orthogonal", "orthogonal Laplacians alone",
     " (the same field as the earlier: the same discretisation)", ""),
    ("template", "both, two sweeps per residual check, orthogonal Laplacians (the template now)",
     "", " (in pairs)"),
    ("no_momentum_predictor", "no momentum predictor", "", ""))


def solver_settings(data: dict) -> str:
    """The fluid's linear-solver settings against the earlier template's
    (``solver_settings.json``, ``settings``): accuracy against the converged run, over the
    time-step error, and the iterations per step."""
    rows = [("| setting (from the earlier template) | rms dU / U_b | / time-step error | "
             "p cycles, U sweeps per step |"), "|---|---|---|---|"]
    for key, label, note, sweeps_note in SOLVER_SETTINGS:
        r = data["settings"][key]
        its = r["iterations_per_step"]
        u = [its[c] for c in ("Ux", "Uy", "Uz") if c in its]
        sweeps = f"{sum(u):.1f}" if u else "-"
        rows.append(f"| {label} | {_short(r['rms_difference_to_reference'])}{note} | "
                    f"{_short(r['difference_over_time_step_error'])} | {its['p']:.1f}, "
                    f"{sweeps}{sweeps_note} |")
    return "\n".join(rows) + f"\n\n{_written_by(data['command'])}"


#: the plates of ``stretch_by_depth.json`` (each record's ``label``), their rows' labels (with
#: the record's s0 and solid time filled in) and their free (unanchored) layers
STRETCH_PLATES = (
    ("channel_erosion_reduced.toml (Phic = 1000, 40 cells), window 1900",
     "the thesis's lattice, 12 + 2 layers (2.4 per fluid cell), thesis G0, at {t:.1f} s", 12),
    (("channel_erosion_reduced.toml with solid_layers = 5 (the fluid's lattice, Phic = 1000, "
      "40 cells), window 650"),
     "the fluid's lattice, 5 + 2 layers, thesis G0 (s0 = {s0:.4f}), at {t:.1f} s", 5))


def stretch_by_depth(data: dict) -> str:
    """The largest bond stretch over s0 per lattice layer, 0 = top (``stretch_by_depth.json``,
    ``records``): layers 0-5, then the range over the free layers below them."""
    shown = 6
    rows = ["| plate | layer 0 | " + " | ".join(str(n) for n in range(1, shown))
            + " | deeper |", "|---|" + "---|" * (shown + 1)]
    commands = []
    for label, row, free in STRETCH_PLATES:
        r = next(r for r in data["records"] if r["label"] == label)
        largest = [layer["max"] for layer in r["layers"]]
        below = largest[shown:free]
        deeper = f"{min(below):.2f}-{max(below):.2f}" if below else "(anchored)"
        rows.append(f"| {row.format(t=r['t_solid_s'], s0=r['critical_stretch'])} | "
                    + " | ".join(f"{x:.2f}" for x in largest[:shown]) + f" | {deeper} |")
        commands.append(f"`{r['command']}`")
    return "\n".join(rows) + "\n\nWritten by " + "; ".join(commands) + "."


#: the one-factor variants of the 40-cell case (``erosion_study.json`` records' names), their
#: rows' labels, whether the stress ratio shows its span, and what the row adds to the ratio
ONE_FACTOR = (
    ("thesis_w4", "none (4-step windows, sudden)", False, ""),
    ("fix_thesis_w2", "2-step windows", False, ""),
    ("thesis_w5", "5-step windows", False, ""),
    ("fix_thesis_w6", "6-step windows", False, ""),
    ("thesis40_w4_ramp", "loads ramped over 4 T0 (`coupling.load_ramp_windows=115`)", True, ""),
    ("fix_thesis_w2_ramp", "the same, 2-step windows (230 windows)", True, ""),
    ("thesis40_w4_m2", "two forcing layers (`coupling.marker_layers=2`)", False, " (see below)"),
    ("fix_thesis_w6_c1e5", "damping c = 1e5 (6-step windows)", False, ""),
    ("e500_tau_w1", ("E = 500 Pa, G0 = 1.32e-4 (tau* = E s0 / 3 kept, below the wave's "
                     "threshold; 1-step windows)"), False, ""))


def one_factor(data: dict) -> str:
    """The erosion onset of the 40-cell case, one change at a time (``erosion_study.json``,
    ``records``): milestones [s since the solid started], the intact stress ratio, the layers
    the first 100 detached particles came from."""
    def seconds(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    rows = [("| change | first broken bond [s] | first detachment [s] | to 1000 eroded [s] | "
             "stress ratio, intact | first 100 detached, layers 1-4 from the top |"),
            "|---|---|---|---|---|---|"]
    for name, label, span, note in ONE_FACTOR:
        r = next(r for r in data["records"] if r["name"].split("/")[0] == name)
        intact = r["stress_ratio"]["coupled_before_first_broken_bond"]
        ratio = "-" if intact is None else (
            f"{intact['ratio']:.3f} +- {intact['standard_error']:.3f}"
            + (f" ({intact['span_T0']:.1f} T0)" if span else "") + note)
        first = r["first_100_detached"]
        layers = "/".join(str(n) for n in first["by_layer_from_top"][:4])
        if first["particles"] < 100:
            layers = f"{first['particles']} detached"
        elif first["mean_depth_spacings"] > 2:  # through the depth: say where from
            free = int(r["case"]["solid_layers"].split("+")[0])
            layers += (f": through its depth (mean {first['mean_depth_spacings']:.1f} spacings, "
                       f"{sum(first['by_layer_from_top'][free - 2:free])} from the anchors' "
                       "layers)")
        rows.append(f"| {label} | {seconds(r['first_broken_bond_s'])} | "
                    f"{seconds(r['first_detachment_s'])} | "
                    f"{seconds(r['first_detachment_to_1000_eroded_s'])} | {ratio} | {layers} |")
    records = ", ".join(f"`{name}`" for name, *_ in ONE_FACTOR)
    return "\n".join(rows) + (f"\n\nWritten by `{data['command'].split(':')[0]}`, one record "
                              f"per run (records {records}).")


#: block name -> (record file in benchmarks/results/, renderer)
BLOCKS: dict[str, tuple[str, Callable[[dict], str]]] = {
    "creep-c25e6-2_5mm": ("creep_erosion.json", creep_sweep(2.5e7, 2.5e-3)),
    "ibm-multidirect": ("ibm.json", multidirect),
    "wall-at-rest-40": ("ibm.json", wall_at_rest(AT_REST_40, 40)),
    "interface-offsets-40": ("ibm.json", interface_offsets),
    "ibm-grids": ("ibm.json", ibm_grids),
    "damping-regimes": ("erosion_regimes.json", damping_regimes),
    "ladder-40": ("erosion_law.json", ladder("law_scene_40")),
    "quasi-static-solvers": ("quasi_static_solvers.json", quasi_static_solvers),
    "ladder-56": ("erosion_law.json", ladder("law_scene_56")),
    "wall-reference-as-coupled-40": ("wall_reference.json", wall_reference("as_coupled_40")),
    "wall-reference-offset050-40": ("wall_reference.json", wall_reference("offset050_40")),
    "wall-reference-every-layer-40": ("wall_reference.json", wall_reference("every_layer_40")),
    "wall-reference-held2-40": ("wall_reference.json", wall_reference("held2_40")),
    "wall-reference-as-coupled-56": ("wall_reference.json", wall_reference("as_coupled_56")),
    "body-fitted-grids": ("wall_reference.json", body_fitted_grids("grids_40_56_graded")),
    "wall-ratios-resolved": ("wall_reference.json", wall_ratios(
        ("as_coupled_40_graded", "as_coupled_56_graded", "as_coupled_56"))),
    "cost-reduced": ("cost.json", coupled_cost("reduced", per_round=True)),
    "cost-thesis": ("cost.json", coupled_cost("thesis", per_round=False)),
    "solver-settings": ("solver_settings.json", solver_settings),
    "stretch-by-depth": ("stretch_by_depth.json", stretch_by_depth),
    "erosion-one-factor": ("erosion_study.json", one_factor),
}


def rendered(page: str) -> str:
    """The page with every block written from its record.

    Raises
    ------
    KeyError
        A block whose name is not in :data:`BLOCKS`.
    """
    cache: dict[str, dict] = {}

    def block(match: re.Match) -> str:
        name = match["name"]
        if name not in BLOCKS:
            raise KeyError(f"{PAGE.name}: block {name!r} is not one of {sorted(BLOCKS)}")
        file, render = BLOCKS[name]
        if file not in cache:
            cache[file] = json.loads((RESULTS / file).read_text())
        return f"{match[1]}{render(cache[file])}\n{match[4]}"

    return BLOCK.sub(block, page)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only check that the page is current")
    args = ap.parse_args(argv)
    current = PAGE.read_text()
    wanted = rendered(current)
    if args.check:
        if current != wanted:
            print(f"{PAGE} has tables out of date with their records: run python "
                  "benchmarks/results_page.py", file=sys.stderr)
            return 1
        return 0
    if current != wanted:
        PAGE.write_text(wanted)
        print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
