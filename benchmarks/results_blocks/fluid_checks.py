"""The fluid's and the immersed boundary's check tables: the laminar channel, the laminar
plate and its momentum budget (``fluid_checks.json``, with the interface offsets of
``interface_laminar.json``), the turbulent rigid channel (``channel_re4500.json``), the
exchange round trip and the option's cost (``ibm.json``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from coupler import thesis
from results_blocks.common import short, written_by

RECORDS = Path(__file__).resolve().parents[1] / "results"


def _table(rows: list[tuple[str, str]], closing: str) -> str:
    lines = ["| check | result |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines) + f"\n\n{closing}"


def _requirement(f: dict) -> str:
    """A figure's requirement as a table cell holds it (its bars escaped)."""
    return f["requirement"].replace("|", r"\|")


def _percent(x: float) -> str:
    """A fraction as a percentage of two significant digits: 0.0133 -> '1.3 %'."""
    return f"{100 * x:.2g} %"


def _count(n: int) -> str:
    """A count as a power of ten where it is one (100000 -> '1e5'), else as it is."""
    exponent = round(math.log10(n))
    return f"1e{exponent}" if n == 10**exponent else str(n)


def laminar_channel(data: dict) -> str:
    """The laminar channel against plane Poiseuille flow, and 2 MPI ranks against serial
    (``fluid_checks.json``, ``laminar_channel``, ``laminar_channel_mpi``)."""
    c, mpi = data["checks"]["laminar_channel"], data["checks"]["laminar_channel_mpi"]
    rows = [
        (r"laminar channel, Re 20, 32 cells across: max \|u - 6z(1-z)\| / u_c",
         (f"{short(c['profile_error']['value'])} (requirement "
         f"{_requirement(c['profile_error'])})")),
        ("driving pressure gradient vs 12/Re",
         (f"{100 * c['gradient_relative_off']['value']:+.2f} % (requirement "
         f"{_requirement(c['gradient_relative_off'])})")),
        ("2-rank MPI vs serial (velocity field; pressure gradient)",
         (f"{short(mpi['velocity_off_over_u_c']['value'])} of u_c (requirement "
         f"{_requirement(mpi['velocity_off_over_u_c'])}); "
         f"{short(mpi['gradient_relative_off']['value'])} relative (requirement "
         f"{_requirement(mpi['gradient_relative_off'])})")),
    ]
    return _table(rows, written_by(data["command"]))


#: what the turbulent channel's mean profile and rms peak aim at (relative to MKM)
PROFILE_AIM, RMS_AIM = 0.05, 0.10


def dean_re_tau(reynolds_bulk: float) -> float:
    """Re_tau of Dean's (1978) correlation C_f = 0.073 Re_m^(-1/4), with Re_m the bulk
    Reynolds number on the channel's height: Re_tau = sqrt(0.073 / 2) Re_m^(7/8) / 2."""
    return math.sqrt(0.073 / 2.0) * reynolds_bulk ** 0.875 / 2.0


def turbulent_channel(data: dict) -> str:
    """The turbulent rigid channel against Moser-Kim-Mansour (``channel_re4500.json``), with
    the serial plain channel's cost from ``ibm.json`` (``cost``)."""
    quiet = json.loads((RECORDS / "ibm.json").read_text())["cost"]
    s = data["statistics"]
    g = data["mean_profile_with_u_tau_from_G"]
    scale = g["u_tau_from_G"] / s["nu"]  # 1 / (nu / u_tau)
    box, grid = data["box"], data["grid"]
    dx_plus = box[0] / grid[0] * scale
    thesis_dx_plus = box[2] * scale / thesis.CELLS_PER_HEIGHT  # its cells at this flow's Re_tau
    walls = s["mkm_comparison"]["walls"]
    worst = max(g["u_plus_max_rel_dev_bottom"], g["u_plus_max_rel_dev_top"])
    missed = (f"missed, the grid is {dx_plus / thesis_dx_plus:.1f}x coarser than the thesis's "
              f"({thesis.CELLS_PER_HEIGHT} cells per height, dx+ = {thesis_dx_plus:.1f})"
              if worst > PROFILE_AIM else "met")
    rows = [
        ((f"turbulent channel, Re_b {data['reynolds_bulk']:.0f}, box "
         f"{' x '.join(f'{x:g}' for x in box)} ("
         f"{' x '.join(f'{x * scale:.0f}' for x in box)} wall units), "
         f"{' x '.join(str(n) for n in grid)} cells (dx+ = {dx_plus:.1f})"),
         (f"Re_tau = {g['re_tau_from_G']:.1f} from the mean pressure gradient (Dean's "
         f"correlation: about {dean_re_tau(data['reynolds_bulk']):.0f})")),
        ((f"mean profile u+(z+) vs Moser-Kim-Mansour for z+ <= "
         f"{s['mkm_comparison']['z_plus_max']:g} (u_tau from the pressure gradient)"),
         (f"max deviation {_percent(g['u_plus_max_rel_dev_bottom'])} (bottom), "
         f"{_percent(g['u_plus_max_rel_dev_top'])} (top); aim {_percent(PROFILE_AIM)}: "
         f"{missed}")),
        ("u_rms+ peak vs MKM",
         (f"{100 * walls['bottom']['u_rms_peak_rel_dev']:+.1f} % / "
         f"{100 * walls['top']['u_rms_peak_rel_dev']:+.1f} % (bottom / top), "
         f"{100 * walls['both']['u_rms_peak_rel_dev']:+.1f} % for the two walls folded "
         f"(aim {_percent(RMS_AIM)})")),
        ("cost", (f"{data['cost_core_us_per_cell_step']:.1f} core-us per cell and step "
                 f"({data['ranks']} ranks, shared cores; "
                 f"{quiet['core_us_per_cell_step_plain']:.1f} on one rank: `ibm.json`, "
                 "`cost`)")),
        ("wall time to the statistically steady state",
         (f"{data['wall_time_to_steady_s']:.0f} s (t = {data['steady_from_time']:.0f} h_c/U_b "
         f"from eq. 4.18 plus 10 % noise), {data['wall_time_log_s']:.0f} s for t = "
         f"{data['simulated_time'][1]:g}")),
    ]
    return _table(rows, "Written by `python benchmarks/bench_channel.py --np 2` (`make "
                        "bench-channel`); the one-rank cost by `python benchmarks/bench_ibm.py "
                        "--parts cost`.")


def laminar_plate(data: dict) -> str:
    """The rigid 4-layer plate at Re 20 against plane Poiseuille flow on its effective wall,
    translating, and with the Jacobi predictor (``fluid_checks.json``, ``ibm_plate``,
    ``ibm_plate_translating``, ``ibm_plate_jacobi``)."""
    c = data["checks"]
    plate, moving, jacobi = c["ibm_plate"], c["ibm_plate_translating"], c["ibm_plate_jacobi"]
    shift = plate["wall_shift_dx"]["value"]
    off = jacobi["force_off"]["value"]
    rows = [
        ("profile above the plate vs the parabola on the effective wall",
         (f"max error {short(plate['profile_error']['value'])} of u_c (requirement "
         f"{_requirement(plate['profile_error'])})")),
        ("effective wall position (fitted)",
         (f"{abs(shift):.2f} dx {'below' if shift < 0 else 'above'} the top marker layer "
         f"(requirement {_requirement(plate['wall_shift_dx'])}; the thesis's explicit "
         "scheme: dx/3)")),
        ("no-slip residual at the markers after the iterations",
         (f"{short(plate['residual']['value'])} of U_b (requirement "
         f"{_requirement(plate['residual'])})")),
        ("momentum balance: IBM force + wall shear vs G x fluid volume",
         (f"{short(abs(plate['imbalance']['value']))} (requirement "
         f"{_requirement(plate['imbalance'])})")),
        ("translating plate (u_p = 0.5): Couette-Poiseuille",
         (f"max error {short(moving['profile_error']['value'])} of the peak velocity (requirement "
         f"{_requirement(moving['profile_error'])}); markers move at u_p within "
         f"{short(moving['marker_velocity_off']['value'])} (requirement "
         f"{_requirement(moving['marker_velocity_off'])})")),
        ('what `"jacobi"` costs in accuracy (laminar plate, Re 20, 16 iterations)',
         f"the force on the plate is {_percent(abs(off))} {'lower' if off < 0 else 'higher'} "
         f"than with `\"solve\"` ({jacobi['force_x']['value']:.6f} against "
         f"{jacobi['force_x_solve']['value']:.6f})"
         + (": the one-sweep u* misses the implicit viscous coupling, strongest at low Re"
            if off < 0 else "")),
    ]
    return _table(rows, written_by(data["command"]))


def exchange_and_cost(data: dict) -> str:
    """The exchange round trip and the option's cost per step (``ibm.json``, ``exchange``,
    ``cost``)."""
    x, cost = data["exchange"], data["cost"]
    over = cost["overhead_vs_plain"]
    columns = cost["forcing_markers"]["top_layer"]  # markers in one layer
    layers, nz = cost["markers"] // columns, cost["cells"] // columns
    held = cost["forcing_markers"]["held_interior_2"] // columns
    interior = [over["ibm_jacobi_3"] - over["ibm_jacobi_3_top_layer"],
                over["ibm_jacobi_3_held_interior_2"] - over["ibm_jacobi_3_top_layer"]]
    rows = [
        ((f"exchange round trip, {_count(x['markers'])} markers ({x['bytes_markers'] / 1e6:.1f} MB "
         f"out, {x['bytes_forces'] / 1e6:.1f} MB back), Python <-> C++"),
         (f"socket {x['socket']['median_ms']:.1f} ms median (aim 5 ms); file buffers "
         f"{x['file']['median_ms']:.0f} ms")),
        ((f"cost of the option, markers in {layers} of {nz} cell layers (the thesis's 12/108), "
         f"3 iterations (`bench_ibm.py --parts cost`, {cost['rounds']} rounds, medians; plain "
         f"{1e3 * cost['cpu_s_per_step']['plain']:.0f} ms per step)"),
         (f"{100 * over['ibm_solve_3']:+.0f} % per step with the exact predictor (`predictor = "
         f"\"solve\"`), {100 * over['ibm_jacobi_3']:+.0f} % with `\"jacobi\"` (aim 20 %); "
         f"1 iteration, solve: {100 * over['ibm_solve_1']:+.0f} %. By forcing layers, Jacobi: "
         f"the top layer alone {100 * over['ibm_jacobi_3_top_layer']:+.0f} %, the held interior "
         f"from 2 ({held} of {layers} layers) {100 * over['ibm_jacobi_3_held_interior_2']:+.0f} "
         f"%, every layer {100 * over['ibm_jacobi_3']:+.0f} %: the interior's markers cost "
         f"{100 * min(interior):.0f}-{100 * max(interior):.0f} % of a step over the surface's "
         "alone")),
    ]
    return _table(rows, written_by("python benchmarks/bench_ibm.py --parts exchange,cost"))


#: interface_laminar.json's runs of the budget table's columns: (top layer, every layer) keys
#: per row group, each "<cells>_<marker layers>_co<Co>" (marker layers 1: the top one, 0: all)
INTERFACE_CO_09 = (("32_1_co0.9", "48_1_co0.9"), ("32_0_co0.9", "48_0_co0.9"))
INTERFACE_CO_045 = (("32_1_co0.45", "48_1_co0.45"), ("32_0_co0.45", "48_0_co0.45"))


def _pair(interface: dict, keys: tuple[str, str], value, unit: str = "") -> str:
    """'a / b' of the two grids' runs; a grid without the run is left blank."""
    got = [value(interface[k]) if k in interface else None for k in keys]
    if got[1] is None:
        return f"{got[0]}{unit} /" if got[0] is not None else ""
    return " / ".join(got) + unit


def _offset_zero(run: dict) -> dict:
    return next(r for r in run["runs"] if r["offset"] == 0.0)


def _shares(shares: list[float]) -> str:
    """The marker layers' force shares, top first: '1, then 0' when only the top one forces."""
    if all(s == 0 for s in shares[1:]):
        return f"{shares[0]:.3g}, then 0"
    return f"{shares[0]:.3f}, " + ", ".join(f"{s:+.3f}" for s in shares[1:])


def _budget_rows(c: dict, interface: dict) -> list[tuple[str, str, str]]:
    """The table's rows: (label, top layer, every layer)."""
    top, every = c["budget_top_layer"], c["budget_every_layer"]

    def both(keys, value, unit=""):
        return tuple(_pair(interface, k, value, unit) for k in keys)

    return [
        ("bottom wall's share of the plate's stress, 6-layer plate, 32 cells (test)",
         _percent(top["bottom_share"]["value"]), _percent(every["bottom_share"]["value"])),
        ("the same, 4-layer plate, 32 cells / 6-layer plate, 48 cells (offset 0)",
         *both(INTERFACE_CO_09, lambda r: _percent(_offset_zero(r)["bottom_share"]))),
        ("plane-mean u of the top marker's cell (32 / 48 cells)",
         *both(INTERFACE_CO_09, lambda r: f"{_offset_zero(r)['top_marker_cell_u']:.3f}",
               " U_b")),
        ("largest plane-mean u 2 or more cells below the top marker layer (32 / 48 cells)",
         *both(INTERFACE_CO_09, lambda r: short(_offset_zero(r)["interior_max_u"]), " U_b")),
        ("the same, 3 or more cells below (6-layer plate, 32 cells, test)",
         f"{short(top['interior_below_3']['value'])} U_b",
         f"{short(every['interior_below_3']['value'])} U_b"),
        ("plate's stress / analytic 6 nu U_b / H, offset 0 (32 / 48 cells)",
         *both(INTERFACE_CO_09, lambda r: f"{_offset_zero(r)['lower_over_analytic']:.3f}")),
        ("force on each marker layer / F_plate, top layer first (6-layer plate, 32 cells, test)",
         _shares(top["marker_layer_force_shares"]["value"]),
         _shares(every["marker_layer_force_shares"]["value"])),
        ("laminar optimum offset (stress = analytic within 1e-3), 32 / 48 cells, Co 0.9",
         *both(INTERFACE_CO_09, lambda r: f"{r['optimum']:.3f}")),
        ("the same at Co 0.45, 32 / 48 cells",
         *both(INTERFACE_CO_045, lambda r: f"{r['optimum']:.3f}")),
        ("bottom wall's share at Co 0.45, offset 0, 32 / 48 cells",
         *both(INTERFACE_CO_045, lambda r: _percent(_offset_zero(r)["bottom_share"]))),
    ]


def laminar_budget(data: dict) -> str:
    """Where the laminar plate's momentum goes, per forcing: the test's 6-layer plate at 32
    cells (``fluid_checks.json``, ``budget_top_layer``, ``budget_every_layer``) and the
    interface runs of the 4-layer plate at 32 cells and the 6-layer one at 48
    (``interface_laminar.json``)."""
    interface = json.loads((RECORDS / "interface_laminar.json").read_text())
    lines = ["| | top layer | every layer |", "|---|---|---|"] + [
        f"| {label} | {a} | {b} |" for label, a, b in _budget_rows(data["checks"], interface)]
    used = [k for pair in INTERFACE_CO_09 + INTERFACE_CO_045 for k in pair if k in interface]
    commands = list(dict.fromkeys(interface[k]["command"] for k in used))
    return "\n".join(lines) + (f"\n\nWritten by `{data['command']}`; the interface runs by "
                               + ", ".join(f"`{c}`" for c in commands) + ".")
