"""The immersed wall's blocks (``ibm.json``): the rigid plate's stress on several grids
and interface offsets, the plate at rest per forcing, the multidirect iterations."""

from __future__ import annotations

import math
from collections.abc import Callable

from results_blocks.common import written_by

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
    return "\n".join(lines) + "\n\n" + written_by(
        'python benchmarks/bench_ibm.py --parts "" --turbulent --interface-offset O '
        "--end-time 60 --average-from 15 --run-dir runs/ibm_turb_oO")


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
    return "\n".join(lines) + "\n\n" + written_by("python benchmarks/bench_ibm.py --parts "
                                                    "multidirect")
