"""The solid's and the damping's blocks: the quasi-static plate's linear solves
(``quasi_static_solvers.json``), the damping's regimes (``erosion_regimes.json``), the
bond stretch by depth (``stretch_by_depth.json``), the peridynamics checks
(``solid_checks.json``, with the stability limits, the thesis plate's bond rate and the coupled
window from their own records)."""

from __future__ import annotations

import json
from pathlib import Path

from results_blocks.common import short, written_by


def quasi_static_solvers(data: dict) -> str:
    """The linear solves of the quasi-static plate (``quasi_static_solvers.json``): each
    solver's iterations, wall time and residual from zero and warm."""
    rows = ["| solver | loads | iterations | wall [s] | residual |", "|---|---|---|---|---|"]
    for name, solver in data["solvers"].items():
        for run in solver["runs"]:
            rows.append(f"| {name} | {run['case']} | {run['iterations']} | "
                        f"{run['wall_s']:.2f} | {run['residual']:.1e} |")
    return "\n".join(rows) + f"\n\n{written_by(data['command'])}"


def damping_regimes(data: dict) -> str:
    """The damping's regimes side by side (``erosion_regimes.json``), as the script prints
    them."""
    from erosion_regimes import table

    return f"{table(data)}\n\n{written_by(data['command'])}"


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


#: the records the peridynamics checks' block reads besides ``solid_checks.json``, in
#: benchmarks/results/: the stability limits, the thesis plate's bond rate, the coupled window
#: with either bond pass
SOLID_RECORDS = {"stability": "peridynamics_stability.json", "plate": "peridynamics.json",
                 "window": "nonmatching_kernels.json"}
RECORDS = Path(__file__).resolve().parents[1] / "results"
WINDOW_LINK = ("[2026-12-18-thesis-lattice-under-the-reduced-fluid]"
               "(investigations/2026-12-18-thesis-lattice-under-the-reduced-fluid.md)")


def _joined(values, fmt: str = ".3f") -> str:
    return ", ".join(f"{x:{fmt}}" for x in values)


def _elastic_rows(c: dict) -> list[tuple[str, str]]:
    """The lattice sums, the isotropic stretch, the Poisson ratio and the shear plates."""
    ratios, stretch, nu = c["lattice_ratios"], c["isotropic_stretch"], c["poisson_ratio"]
    plates = {(p["dimension"], p["m"]): p for p in c["shear_plates"]["plates"]}
    fine = (plates["3d", 3], plates["plane_stress", 4])
    m2 = (plates["3d", 2], plates["plane_stress", 2])
    return [
        ("lattice-sum / continuum energy at m = 2, 3, 4 (3D bulk)",
         f"{_joined(ratios['bulk'], '.4f')} (fracture {_joined(ratios['fracture'], '.4f')})"),
        ("isotropic stretch vs lattice sum; lattice calibration vs 9 k s^2/2",
         (f"round-off ({stretch['max_relative_off_lattice_sum']:.1e}); "
         f"{_joined(stretch['lattice_calibration_over_continuum'])} (3D, plane stress, "
         "plane strain)")),
        ("Poisson ratio, uniaxial stress (3D, m = 2 / 4)",
         " / ".join(f"{x:.4f}" for x in nu["poisson_ratio"]) + " (PMB: 1/4)"),
        ("shear plate u_top / (tau h / G), lattice calibration",
         (f"{fine[0]['lattice']:.3f} (3D, m = 3, {fine[0]['free_layers']} layers), "
         f"{fine[1]['lattice']:.3f} (2D, m = 4, {fine[1]['free_layers']} layers); at m = 2 "
         f"({m2[0]['free_layers']} layers) {m2[0]['lattice']:.3f} (3D), {m2[1]['lattice']:.3f} "
         f"(2D): the cubic lattice's own C44 = {m2[0]['c44_over_g']:.3f} G, "
         f"{m2[1]['c44_over_g']:.3f} G")),
        ("continuum calibration, same plates",
         (f"{_joined(p['continuum'] for p in fine)}; at m = 2 "
         f"{_joined(p['continuum'] for p in m2)}")),
    ]


def _dynamic_rows(c: dict) -> list[tuple[str, str]]:
    """Separation work, conservation and the restart."""
    runs = {r["dimension"]: r for r in c["separation_work"]["runs"]}
    flat = runs["3d"]
    motion, restart = c["momentum_energy"], c["restart"]["bit_for_bit"]
    same = [name.upper() if name == "rk3" else name.capitalize() for name in restart]
    return [
        ("separation work / (G0 A), m = 2",
         (f"lattice {flat['lattice']:.4f}; continuum {flat['continuum']:.4f} (the lattice-sum "
         f"ratio {flat['fracture_ratio']:.4f}); 2D (plane stress, strain) lattice "
         f"{runs['plane_stress']['lattice']:.4f}, {runs['plane_strain']['lattice']:.4f}; "
         f"continuum {runs['plane_stress']['continuum']:.4f}, "
         f"{runs['plane_strain']['continuum']:.4f} (ratio "
         f"{runs['plane_stress']['fracture_ratio']:.4f})")),
        ("momentum / energy, 1000 steps at half the stable step",
         "round-off (" + ", ".join(f"{x:.1e}" for x in
                                    motion["momentum_change_over_scale"].values())
         + f", {' and '.join(same)}) / {short(motion['energy_worst_relative'])}"),
        ("restart from HDF5",
         f"bit-for-bit ({' and '.join(same)})" if all(restart.values()) else "differs: " + ", ".join(
             name for name, ok in restart.items() if not ok)),
    ]


def _recorded_rows(c: dict, stability: dict, plate: dict, window: dict) -> list[tuple[str, str]]:
    """The stability limits and the thesis plate (their own records) and the two bond passes."""
    limits = stability["results"]
    schemes: dict[str, list[str]] = {}
    for r in limits:
        schemes.setdefault(r["integrator"], []).append(f"{r['m']:g}")
    which = "; ".join(f"{'RK3' if k == 'rk3' else k.capitalize()} m = {', '.join(ms)}"
                      for k, ms in schemes.items())
    rate, aim = plate["bond_updates_per_s"], 1.5e8
    passes, bar = c["stencil_csr"]["passes"], c["stencil_csr"]["bar"]
    same = all(p["same_breaks"] for p in passes) and bar["same_breaks"] and bar["same_eroded"]
    speedup = window["solid_speedup_of_stencil"]["window_steps_2"]
    return [
        (f"measured stability limit / computed bound ({which})",
         (f"{_joined(r['measured_over_computed'] for r in limits)}; the thesis's dt_max is "
         f"{_joined((1 / r['measured_over_thesis'] for r in limits), '.2f')} of the real limit")),
        ((f"thesis plate 288 x 144 x 14, m = 2 ({plate['bonds'] / 1e6:.1f} M bonds, "
         f"{plate['bytes_per_bond']:.1f} bytes per bond)"),
         (f"{rate / 1e8:.2f}e8 bond updates/s on {plate['machine']['cores']} shared cores "
         f"({plate['machine']['numba_threads']} threads; aim {short(aim)}: "
         f"{'met' if rate >= aim else 'not shown'}), {plate['speedup_over_numpy']:.0f}x a "
         "numpy implementation")),
        (("stencil bond pass (default) against the CSR pass "
         "(`tests/peridynamics/test_peridynamics_stencil.py`)"),
         (f"same forces to {short(max(p['force_off_over_largest'] for p in passes))} of the "
         f"largest, {'same' if same else 'different'} breaks, same damage (to "
         f"{short(bar['damage_off'])}), on {len(passes)} lattices; the coupled solid's window "
         f"{speedup:.2f}x faster on the thesis lattice ({WINDOW_LINK})")),
    ]


def peridynamics_checks(data: dict) -> str:
    """The peridynamics checks (``solid_checks.json``, ``checks``), with the stability limits
    (``peridynamics_stability.json``), the thesis plate's bond rate (``peridynamics.json``)
    and the coupled window with either bond pass (``nonmatching_kernels.json``) from their
    records."""
    other = {key: json.loads((RECORDS / file).read_text()) for key, file in SOLID_RECORDS.items()}
    c = data["checks"]
    rows = ["| check | result |", "|---|---|"] + [
        f"| {check} | {result} |" for check, result in
        _elastic_rows(c) + _dynamic_rows(c) + _recorded_rows(c, **other)]
    return "\n".join(rows) + (
        f"\n\nWritten by `{data['command']}`; the stability limits by "
        f"`{other['stability']['command']}`, the thesis plate by `{other['plate']['command']}`, "
        f"the coupled window by `{other['window']['command']}`.")
