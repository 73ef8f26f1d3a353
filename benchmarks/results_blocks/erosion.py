"""The erosion blocks: the flow-speed ladders (``erosion_law.json``), the plate alone
under a steady stress (``creep_erosion.json``), the onset study's one-factor runs
(``erosion_study.json``)."""

from __future__ import annotations

import math
from collections.abc import Callable

from results_blocks.common import named, short, written_by


def ladder(name: str) -> Callable[[dict], str]:
    """A flow-speed ladder of ``erosion_law.json`` (``ladders``): its runs as a table."""
    def render(data: dict) -> str:
        from erosion_study import ladder_table

        record = named(data["ladders"], name)
        return f"{ladder_table(record)}\n\n{written_by(record['command'])}"

    return render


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
        return "\n".join(rows) + f"\n\n{written_by(data['command'])}"

    return render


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


#: the resolution-and-lattice runs of the onset study (``erosion_study.json`` records' names),
#: in the table's order after the thesis's row
RESOLUTION = ("thesis_w4", "match40_w4", "thesis56_w4", "match56_w4", "thesis96_w4")
#: the plate's height [L0] and the time scale L0 / U0 [s] of the study's scenes (L0 = 0.1 m,
#: U0 = 0.5 m/s): a run's particle layers per fluid cell, its end in seconds since the solid
#: started
PLATE_HEIGHT_L0, T0_S = 0.125, 0.2


def onset_resolution(data: dict) -> str:
    """The erosion onset against the fluid's resolution and the solid's lattice
    (``erosion_study.json``, ``thesis`` and ``records``): milestones [s since the solid
    started], the intact stress ratio, the layers the first 100 detached particles came from,
    the wall time."""
    runs = [next(r for r in data["records"] if r["name"].split("/")[0] == name)
            for name in RESOLUTION]
    thesis_g0 = runs[0]["case"]["fracture_energy_J_m2"]  # the thesis's material

    def lattice(case: dict) -> str:
        free = int(case["solid_layers"].split("+")[0])
        if case.get("solid_lattice") != "the fluid's":
            per_cell = free / (PLATE_HEIGHT_L0 * case["cells_per_height"])
            return f"{case['solid_layers']} ({per_cell:.2g} per cell)"
        if case["fracture_energy_J_m2"] == thesis_g0:
            return f"{case['solid_layers']}, the fluid's"
        mantissa, exponent = f"{case['fracture_energy_J_m2']:.2e}".split("e")
        return (f"{case['solid_layers']}, the fluid's (G0 {mantissa}e{int(exponent)}: the "
                "thesis's s0)")

    def row(cells: list[str]) -> str:
        return "|" + "".join(f" {c} |" if c else " |" for c in cells)

    thesis = data["thesis"]
    rows = [("| fluid cells per height | solid lattice | first broken bond [s] | first "
             "detachment [s] | to 1000 eroded [s] | stress ratio, intact | first 100 detached, "
             "layers 1-4 from the top | wall time |"), "|---|" + "---|" * 7,
            row(["thesis (Table 4.1 scene)", f"{thesis['solid_layers']}, the fluid's",
                 f"~{thesis['first_broken_bond_s']:g}", f"{thesis['first_detachment_s']:g}",
                 f"{thesis['first_detachment_to_1000_eroded_s']:g}",
                 f"{thesis['stress_ratio_before_rupture']:g}", thesis["where"].split(",")[0],
                 ""])]
    for r in runs:
        cells = r["case"]["cells_per_height"]
        if r["first_detachment_s"] is None:  # the span before it is the whole run
            end = (r["ended"]["fluid_time_T0"] - r["coupling_began_T0"]) * T0_S
            detached = f"not reached (run to {end:.2f} s: {r['ended']['bonds_broken']} bonds)"
            to_1000, layers = "", ""
            intact = r["stress_ratio"]["coupled_before_first_detachment"]
            span = f"{intact['span_T0']:.1f} T0, to the run's end"
        else:
            detached = f"{r['first_detachment_s']:.2f}"
            k1000 = r["first_detachment_to_1000_eroded_s"]
            to_1000 = (f"{k1000:.2f}" if k1000 is not None
                       else f"- (ended at {r['ended']['eroded']} eroded, see below)")
            layers = "/".join(str(n) for n in r["first_100_detached"]["by_layer_from_top"][:4])
            intact = r["stress_ratio"]["coupled_before_first_broken_bond"]
            span = f"{intact['span_T0']:.1f} T0"
        label = f"{cells} (the thesis's dx)" if cells == thesis["cells_per_height"] else str(cells)
        ratio = f"{intact['ratio']:.3f} +- {intact['standard_error']:.3f} ({span})"
        rows.append(row([label, lattice(r["case"]), f"{r['first_broken_bond_s']:.2f}", detached,
                         to_1000, ratio, layers, f"{r['wall_s']:.0f} s"]))
    records = ", ".join(f"`{name}`" for name in RESOLUTION)
    return "\n".join(rows) + (f"\n\nWritten by `{data['command'].split(':')[0]}`, one record "
                              f"per run (records {records}; the thesis's row its `thesis`).")


#: the runs that chose the law scene's strength and lattice (``erosion_study.json`` records'
#: names) and their rows' labels: the thesis's material (G0 = 1.32e-3 J/m^2) and lattice, then
#: weaker, then the fluid's lattice (``channel_erosion_law.toml``)
LAW_RUNS = (
    ("phic1000_13s", "thesis G0, the thesis's lattice (`channel_erosion_reduced.toml`)"),
    ("thesis_lattice_g0_quarter", "G0 / 4, the thesis's lattice"),
    ("thesis_lattice_g0_0176", "G0 x 0.176, the thesis's lattice"),
    ("erosion_law", "**G0 / 4, the fluid's lattice: `channel_erosion_law.toml`**"))


def law_runs(data: dict) -> str:
    """The runs that chose the law scene (``erosion_study.json``, ``records``): the material
    and lattice, milestones [s since the solid started], where the run ended, what it eroded."""
    def seconds(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    rows = [("| run | G0 [J/m^2] | solid layers | first broken bond [s] | first detachment [s] "
             "| first detachment to 1000 eroded [s] | run's end [s] | eroded | bonds broken |"),
            "|---|" + "---|" * 8]
    for name, label in LAW_RUNS:
        r = named(data["records"], name)
        case, ended = r["case"], r["ended"]
        end_s = (ended["fluid_time_T0"] - r["coupling_began_T0"]) * T0_S
        rows.append(f"| {label} | {short(case['fracture_energy_J_m2'])} | "
                    f"{case['solid_layers']} | {seconds(r['first_broken_bond_s'])} | "
                    f"{seconds(r['first_detachment_s'])} | "
                    f"{seconds(r['first_detachment_to_1000_eroded_s'])} | {end_s:.1f} | "
                    f"{ended['eroded']} | {ended['bonds_broken']} |")
    records = ", ".join(f"`{name}`" for name, _ in LAW_RUNS)
    return "\n".join(rows) + (f"\n\nWritten by `{data['command'].split(':')[0]}`, one record "
                              f"per run (records {records}).")
