"""The stability maps' block of docs/results.md ("Stability maps"): each map's stable /
detected / undetected runs from ``erosim bench``'s record of the full maps
(``bench/stability/bench.json``), with the split damping's map (``bench/damping/bench.json``)."""

from __future__ import annotations

import json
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
