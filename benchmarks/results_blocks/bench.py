"""The blocks of ``erosim bench``'s records in docs/results.md: the quick bench's speed
against accuracy charts as tables and its recommended settings (``bench/bench.json``); the
stability maps' stable / detected / undetected runs (the full maps, ``bench/stability/bench.json``,
with the split damping's map, ``bench/damping/bench.json``)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

RECORDS = Path(__file__).resolve().parents[1] / "results"
#: the record of the split damping's map, in benchmarks/results/
DAMPING_MAP = "bench/damping/bench.json"
#: the maps' rows: the bench's part -> its label, in the table's order
MAPS = {"stability_solid_step": "solid step over its bound",
        "stability_damping": "solid damping",
        "stability_courant": "fluid Courant number",
        "window": "coupling window and scheme",
        "stability_density": "density ratio and added mass"}
#: the commands that wrote the two records (those records predate erosim bench's ``command``)
STABILITY_COMMAND = ("erosim bench --parts stability_solid_step,stability_damping,"
                     "stability_courant,stability_density,window -o "
                     "benchmarks/results/bench/stability")
DAMPING_COMMAND = "erosim bench --parts stability_damping -o benchmarks/results/bench/damping"


def _counts(statuses: list[str]) -> str:
    stable, detected = statuses.count("stable"), statuses.count("detected failure")
    return f"{stable} / {detected} / {statuses.count('failure the checks missed')}"


def stability_maps(data: dict) -> str:
    """Stable / detected / undetected per map (``outcome_counts``), the damping map's split runs
    (``results.stability_damping.points`` of ``bench/damping/bench.json``) added to its row."""
    parts = set(data["meta"]["part_wall_s"])
    if parts != set(MAPS):
        raise ValueError(f"bench/stability/bench.json holds the parts {sorted(parts)}, the "
                         f"command {STABILITY_COMMAND!r} names {sorted(MAPS)}")
    damping = json.loads((RECORDS / DAMPING_MAP).read_text())
    split = [p["status"] for p in damping["results"]["stability_damping"]["points"]
             if p["damping_scheme"] == "split"]
    rows = ["| map | stable / detected / undetected |", "|---|---|"]
    for part, label in MAPS.items():
        counts = data["outcome_counts"][part]
        cell = (f"{counts['stable']} / {counts['detected failure']} / "
                f"{counts['failure the checks missed']}")
        if part == "stability_damping":
            cell += (f"; split from the step ({damping['meta']['date'].split()[0]}, "
                     f"`benchmarks/results/bench/damping/`) {_counts(split)} more")
        rows.append(f"| {label} | {cell} |")
    # records written since erosim bench names its command carry it in their meta
    command = data["meta"].get("command", STABILITY_COMMAND)
    return "\n".join(rows) + (f"\n\nWritten by `{command}`; the split damping's runs "
                              f"by `{damping['meta'].get('command', DAMPING_COMMAND)}`.")


def _table(head: list[str], rows: list[list[str]]) -> str:
    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"
    return "\n".join([line(head), "|" + "---|" * len(head)] + [line(r) for r in rows])


def _quick_command(data: dict) -> str:
    """The command of the quick record (``bench/bench.json``) and of its reruns merged into it."""
    meta = data["meta"]
    first = meta.get("command", "erosim bench --quick -o benchmarks/results/bench")
    reruns = [r["command"] for r in meta.get("reruns", []) if "command" in r]
    return (f"Written by `{first}`"
            + "".join(f", then `{c}` (merged into the record)" for c in reruns) + ".")


def speed_chart(part: str) -> Callable[[dict], str]:
    """One speed-against-accuracy chart of the quick bench (``bench/bench.json``, ``results``):
    its points as a table, cost in core-seconds per T0 (fluid and coupled runs) or per simulated
    second (the solid)."""
    def render(data: dict) -> str:
        r = data["results"][part]
        if part == "resolution":
            table = _table(["cells per h_c", "profile error / u_c", "cost [core-s / T0]"],
                           [[str(p["cells_per_height"]), f"{p['error']:.2g}", f"{p['cost']:.2g}"]
                            for p in r["points"]])
        elif part == "multidirect":
            table = _table(["N_s", "no-slip residual / U_b", "momentum imbalance",
                            "cost [core-s / T0]"],
                           [[str(p["iterations"]), f"{p['residual']:.2g}",
                             f"{p['momentum_imbalance']:.1e}", f"{p['cost']:.2g}"]
                            for p in r["points"]])
        elif part == "window":
            table = _table(["plate", "scheme", "window [steps]", "displacement error",
                            "window-mean load error", "cost [core-s / T0]"],
                           [[p["plate"], p["scheme"], str(p["window_steps"]),
                             f"{p['error_displacement']:.2g}", f"{p['error_load']:.1e}",
                             f"{p['cost']:.2g}"] for p in r["speed"]])
        elif part == "solid_step":
            table = _table(["integrator", "safety factor", "step / bound", "error",
                            "cost [core-s / s]"],
                           [[p["integrator"], f"{p['safety_factor']:g}",
                             f"{p['dt_over_bound']:.2f}", f"{p['error']:.2g}",
                             f"{p['cost']:.2g}"] for p in r["points"]])
        elif part == "horizon":
            table = _table(["m", "calibration", "u / (tau h / G)", "bonds (16 x 16 x 14)",
                            "cost [core-s / s]"],
                           [[str(p["m"]), p["calibration"], f"{p['ratio']:.3f}",
                             f"{p['bonds_16x16x14']:.2g}", f"{p['cost']:.2g}"]
                            for p in r["points"]])
        else:
            raise ValueError(f"no speed chart {part!r}")
        return f"{table}\n\n{_quick_command(data)}"

    return render


def recommended(data: dict) -> str:
    """The cheapest measured setting per knob and requested accuracy, found from the quick
    record's points by the bench's own rule (:func:`coupler.bench.report.recommendations`),
    beside today's scene default."""
    from coupler.bench.report import recommendations

    rows = [[x["knob"], x["measure"], f"{x['target']:g}", x["setting"],
             "-" if x["cost"] is None else f"{x['cost']:.2g}", str(x["default"])]
            for x in recommendations(data["results"])]
    table = _table(["knob", "measure", "requested", "cheapest measured setting", "its cost",
                    "scene default"], rows)
    return f"{table}\n\n{_quick_command(data)}"
