"""The split damping's checks block of docs/results.md ("The damping: c in SI or as Phic"):
the wave and the thesis's damping number from ``solid_checks.json``, with the cost of a
coupled window (``damping_cost.json``), the order against the explicit scheme
(``damping_order.json``) and the damping map (``bench/damping/bench.json``) from their own
records."""

from __future__ import annotations

import json
from pathlib import Path

from results_blocks.common import short

RECORDS = Path(__file__).resolve().parents[1] / "results"
#: the records the block reads besides ``solid_checks.json``, in benchmarks/results/
DAMPING_RECORDS = {"cost": "damping_cost.json", "order": "damping_order.json",
                   "map": "bench/damping/bench.json"}
#: the command that wrote bench/damping/bench.json (the bench's record does not name it)
MAP_COMMAND = "erosim bench --parts stability_damping -o benchmarks/results/bench/damping"


def _e(x: float) -> str:
    """One significant digit, the exponent unpadded: 2e4, 3e7; 0 as 0."""
    if x == 0:
        return "0"
    mantissa, exponent = f"{x:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _cost_row(cost: dict) -> tuple[str, str]:
    """The wall time of a coupled window per setting, against the SI reading's two runs."""
    runs = cost["runs"]
    si = [r for r in runs if r["setting"] == "c = 1000 SI"]
    split = next(r for r in runs if r["setting"] == "Phic = 1000, split")
    explicit = next(r for r in runs if r["setting"] == "Phic = 1000, explicit")
    mean = sum(r["wall_per_window_s"] for r in si) / len(si)
    # the split takes one step a coupled window (its step, the undamped bound, is longer than
    # a window and is cut to it), so the explicit run's steps over the split's are its steps
    # a window
    steps = explicit["solid_steps_total"] / split["solid_steps_total"]
    return ((f"cost of a coupled window of the reduced erosion scene ({si[0]['windows_timed']} "
             f"windows timed per run, {len(runs)} runs in one command)"),
            (f"c = 1000 SI {si[0]['wall_per_window_s']:.3f} and {si[-1]['wall_per_window_s']:.3f}"
             f" s (first and last run, {100 * cost['si_runs_spread']:.1f} % apart); Phic = 1000 "
             f"split {split['wall_per_window_s']:.3f} s "
             f"({split['wall_per_window_s'] / mean:.2f}x their mean; solid "
             f"{split['parts_s']['solid']:.3f} s, one step a window, at most "
             f"{1e3 * split['solid_time_step_s']:.1f} ms); Phic = 1000 explicit "
             f"{explicit['wall_per_window_s']:.3f} s ({explicit['wall_per_window_s'] / mean:.2f}x;"
             f" {steps:.0f} steps of {1e3 * explicit['solid_time_step_s']:.2f} ms a window, "
             f"solid {explicit['parts_s']['solid']:.2f} s)"))


def _order_row(order: dict) -> tuple[str, str]:
    """The split's and the explicit scheme's orders between halvings of the step."""
    runs = {(r["damping"], r["scheme"]): r for r in order["runs"]}
    low, high = sorted({c for c, _ in runs})

    def orders(c, scheme, which):
        return ", ".join(f"{x:.2f}" for x in runs[c, scheme]["orders"][which])

    ratios = [e / s for e, s in zip(runs[high, "explicit"]["errors"],
                                    runs[high, "split"]["errors"], strict=True)]
    return ((f"split against explicit where both are stable (a 6 x 6 x 14 plate of the "
             f"thesis's material and spacing in a shear mode and a seeded rough field, "
             f"{order['duration_s']:.2f} s, against an explicit run at 1/64 of the step; "
             f"`pytest tests/peridynamics/test_split_damping.py` asserts the c = {_e(low)} "
             "orders)"),
            (f"c = {_e(low)}: split's error falls as dt^2 (orders "
             f"{orders(low, 'split', slice(1, None))}; the explicit scheme's own "
             f"{orders(low, 'explicit', slice(1, None))}, its damping at the half-step "
             f"velocity); c = {_e(high)}: split {orders(high, 'split', slice(0, 2))} until "
             f"the reference's own error (explicit {orders(high, 'explicit', slice(1, None))}), "
             f"split's error {min(ratios):.0f}-{max(ratios):.0f}x smaller than the explicit's"))


def _measured_rows(c: dict) -> list[tuple[str, str]]:
    """The wave of relative motion and Phic = 1000 at 0.9 x the undamped bound."""
    short_wave, long_wave = c["split_wave"]["waves"]
    t = c["split_thesis_damping"]
    return [
        ("a wave of relative motion alone (a periodic block, the bonds' force taken out)",
         (f"{short_wave['spacings']} spacings at c h / rho_s = {short_wave['c_h_over_rho']:g} a "
          f"step: {short_wave['factor']:.4f} against its exact decay exp(-c lambda t / rho_s) "
          f"= {short_wave['exact']:.4f} ({100 * short_wave['relative_off']:.1f} % off), order "
          f"{short_wave['order']:.2f} on halving the step; {long_wave['spacings']} spacings "
          f"(the reduced scene's surface wave) at Phic = 1000 and the undamped step "
          f"(c h / rho_s = {long_wave['c_h_over_rho']:g}): {long_wave['factor']:.4f} against "
          f"{long_wave['exact']:.4f} ({100 * long_wave['relative_off']:.2f} % off)")),
        ((f"Phic = 1000 at {t['time_step_over_undamped_bound']:g} x the undamped bound "
          f"({t['time_step_over_explicit_bound']:.1f}x the explicit damped bound)"),
         ("stable" + ("; the explicit damping at that step stopped by the solver's check"
                      if t["explicit_stopped_at_that_step"] else "; the explicit damping at "
                      "that step NOT stopped")
          + f"; under 1 Pa of shear the plate comes to rest at the undamped solver's static "
          f"deflection (dynamic relaxation) to {short(t['static_relative_off'])} after "
          f"{t['duration_s']:g} s (kinetic energy {short(t['kinetic_over_work'])} of the loads' "
          f"work); the energy balance closes to {100 * t['balance_off_over_work']:.2f} % of the "
          "loads' work with the damping's work counted")),
    ]


def _map_row(bench: dict) -> tuple[str, str]:
    """The damping map: stable / detected / undetected per scheme, over c and the step."""
    points = bench["results"]["stability_damping"]["points"]
    steps = sorted({p["dt_over_undamped_bound"] for p in points})
    dampings = sorted({p["damping"] for p in points})
    counts = []
    for scheme in ("explicit", "split"):
        status = [p["status"] for p in points if p["damping_scheme"] == scheme]
        stable, detected = status.count("stable"), status.count("detected failure")
        note = " (no bound from the damping)" if stable == len(status) else ""
        counts.append(f"{scheme}: {stable} stable, {detected} detected, "
                      f"{len(status) - stable - detected} undetected{note}")
    return ((f"damping map, the bench's 12 x 12 block at {' and '.join(f'{s:g}' for s in steps)}"
             f" x the undamped bound, c = {_e(dampings[0])} ... {_e(dampings[-1])} "
             f"({bench['meta']['total_wall_s']:.0f} s; figure "
             "`benchmarks/results/bench/damping/stability_damping.png`)"),
            "; ".join(counts))


def split_damping_checks(data: dict) -> str:
    """The split damping's checks (``solid_checks.json``, ``checks``: ``split_wave``,
    ``split_thesis_damping``), with the cost, the order and the damping map from their
    records."""
    other = {key: json.loads((RECORDS / file).read_text())
             for key, file in DAMPING_RECORDS.items()}
    rows = [_cost_row(other["cost"]), _order_row(other["order"]),
            *_measured_rows(data["checks"]), _map_row(other["map"])]
    return "\n".join(["| check | result |", "|---|---|"]
                     + [f"| {check} | {result} |" for check, result in rows]) + (
        f"\n\nWritten by `{data['command']}` (the wave, Phic = 1000 at the undamped bound); the "
        f"cost by `{other['cost']['command']}`, the orders by `{other['order']['command']}`, "
        f"the damping map by `{MAP_COMMAND}`.")
