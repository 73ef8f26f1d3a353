"""The erosion-onset study's records: one per coupled run, against the thesis's milestones.

Each record says what the case is (fluid cells per channel height, solid layers through the
plate, forcing marker layers, how the loads start, window steps, the solid's material) and what
it did, in the thesis's clock (seconds since the solid started): the first broken bond, the
first detachment, the time from it to 1000 eroded; where the first 100 detached particles sat
(layers from the top); the plate's streamwise drag over the rigid top wall's stress, intact
and before the first detachment, with its standard error (a lower bound over spans of a few
T0: the wall stresses of this box stay correlated for 3-5 T0); the wall time of its windows
(the set-up left out) and the core-hours.

    .venv/bin/python benchmarks/erosion_study.py RUN [RUN ...] [--output FILE]

A RUN is the work folder of ``benchmarks/bench_nonmatching.py`` (its ``window_steps_*``
folders) or a coupled case folder (with ``history.h5``); records of earlier studies in FILE
are kept unless a RUN replaces them (same name). Writes
``benchmarks/results/erosion_study.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_nonmatching import summarise

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "erosion_study.json"

#: The thesis's Table 4.1 scene: milestones in seconds since the solid started (its 5.9).
THESIS = {"first_broken_bond_s": 2.4, "first_detachment_s": 4.72,
          "first_detachment_to_1000_eroded_s": 2.7, "stress_ratio_before_rupture": 0.96,
          "where": "at the surface, two erosion channels", "cells_per_height": 96,
          "solid_layers": "12 + 2"}


def cases(paths: list[Path]) -> list[Path]:
    """The coupled case folders under the given runs."""
    found = []
    for p in paths:
        if (p / "history.h5").exists():
            found.append(p)
        else:
            found += sorted(q.parent for q in p.glob("*/case/history.h5"))
    if not found:
        raise SystemExit(f"no coupled case (history.h5) under {', '.join(map(str, paths))}")
    return found


def record(case: Path) -> dict:
    """The study's record of one coupled case."""
    meta = json.loads((case / "erosim_case.json").read_text())
    scene = meta["scene"]
    domain, plate, coupling, solid = (scene[k] for k in ("domain", "plate", "coupling",
                                                        "solid"))
    s = summarise(case, int(coupling["spinup_windows"]))
    with h5py.File(case / "history.h5") as h:
        t0 = float(h["static"].attrs["T0"])
        wall_s = float(h["windows/timing"][:].sum())
        ranks = int(meta.get("ranks", 1))
    course = s["course"]
    start = s["stress_ratio"]["coupled_before_first_broken_bond"]
    start_t0 = start["window"][0] if start else None

    def since_solid(t: float | None) -> float | None:
        return None if t is None or start_t0 is None else (t - start_t0) * t0

    first, k1000 = course["first_detachment_T0"], course["eroded_1000_T0"]
    cells = round(domain["nx"] / domain["lx"])
    ramp = int(coupling.get("load_ramp_windows", 0))
    return {
        "name": f"{case.parent.parent.name}/{case.parent.name}",
        "case": {"cells_per_height": cells,
                 "solid_layers": f"{plate.get('solid_layers') or 'matching'} + 2",
                 "forcing_layers": coupling["marker_layers"],
                 "start": f"loads ramped over {ramp} windows" if ramp else "sudden release",
                 "window_steps": coupling["window_steps"],
                 "youngs_modulus_Pa": solid["youngs_modulus"],
                 "fracture_energy_J_m2": solid["fracture_energy"],
                 "damping": solid["damping"], "box_L0": [domain["lx"], domain["ly"]]},
        "coupling_began_T0": start_t0,
        "first_broken_bond_s": since_solid(course["first_broken_bond_T0"]),
        "first_detachment_s": since_solid(first),
        "first_detachment_to_1000_eroded_s": None if first is None or k1000 is None
        else (k1000 - first) * t0,
        "first_100_detached": course["first_detached"],
        "stress_ratio": {k: v for k, v in s["stress_ratio"].items() if k != "spinup_from_0.5_T0"},
        "ended": {"fluid_time_T0": s["fluid_time_T0"][1], "eroded": s["eroded_at_end"],
                  "bonds_broken": s["bonds_broken_at_end"],
                  "undulation_rms_spacings": course["at_T0"][-1]["undulation_rms"]
                  if course["at_T0"] else None},
        "wall_s": wall_s, "core_hours": wall_s * max(ranks, 2) / 3600.0,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="bench_nonmatching work folders "
                        "or coupled case folders")
    parser.add_argument("--output", type=Path, default=OUT)
    args = parser.parse_args()
    old = json.loads(args.output.read_text()).get("records", []) if args.output.exists() else []
    new = [record(c) for c in cases(args.runs)]
    names = {r["name"] for r in new}
    records = [r for r in old if r["name"] not in names] + new
    out = {"what": "erosion-onset study: milestones in seconds since the solid started",
           "command": "python benchmarks/erosion_study.py " + " ".join(map(str, args.runs)),
           "thesis": THESIS,
           "stress_ratio_note": "the plate's whole streamwise drag over the top wall's stress "
                                "(G h = tau_plate + tau_top per step); standard errors over "
                                "spans of a few T0 are lower bounds (the box's wall stresses "
                                "stay correlated 3-5 T0)",
           "records": records}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=2) + "\n")
    for r in new:
        sr = r["stress_ratio"]["coupled_before_first_broken_bond"]
        print(f"{r['name']}: first bond {r['first_broken_bond_s']}, first detachment "
              f"{r['first_detachment_s']} s; ratio intact "
              f"{sr['ratio'] if sr else float('nan'):.3f}"
              f" +- {sr['standard_error'] if sr else float('nan'):.3f}; "
              f"first 100 by layer {(r['first_100_detached'] or {}).get('by_layer_from_top')}")
    print(f"wrote {args.output} ({len(records)} records)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
