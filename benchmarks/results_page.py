"""docs/results.md's tables, and those of the investigations' pages (docs/investigations/), made
from their records in benchmarks/results/*.json.

A page's prose is written by hand. A table that a record holds is a block of the page between
``<!-- results: NAME -->`` and ``<!-- /results -->``; this script writes each block from its
record (:data:`BLOCKS`: the JSON file and the function that renders it, from the subject's
module of benchmarks/results_blocks/), the table followed by the command that wrote the record,
so a number on the page is the one in its JSON. A test
(tests/benchmarks/test_results_page.py) fails when a block of any page differs from its record.

Usage::

    python benchmarks/results_page.py           # rewrite the pages' blocks
    python benchmarks/results_page.py --check   # exit status 1 if a block is out of date
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from results_blocks import (
    bench,
    cost,
    coupled_checks,
    damping,
    erosion,
    fluid_checks,
    immersed_wall,
    reference_walls,
    report,
    solid,
)

PAGE = ROOT / "docs" / "results.md"
INVESTIGATIONS = ROOT / "docs" / "investigations"
RESULTS = ROOT / "benchmarks" / "results"
BLOCK = re.compile(r"(<!-- results: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /results -->)",
                   re.DOTALL)


#: block name -> (record file in benchmarks/results/, renderer)
BLOCKS: dict[str, tuple[str, Callable[[dict], str]]] = {
    "creep-c25e6-2_5mm": ("creep_erosion.json", erosion.creep_sweep(2.5e7, 2.5e-3)),
    "fluid-laminar-channel": ("fluid_checks.json", fluid_checks.laminar_channel),
    "fluid-turbulent-channel": ("channel_re4500.json", fluid_checks.turbulent_channel),
    "ibm-laminar-plate": ("fluid_checks.json", fluid_checks.laminar_plate),
    "ibm-exchange-cost": ("ibm.json", fluid_checks.exchange_and_cost),
    "ibm-laminar-budget": ("fluid_checks.json", fluid_checks.laminar_budget),
    "ibm-multidirect": ("ibm.json", immersed_wall.multidirect),
    "coupled-checks": ("coupled_checks.json", coupled_checks.coupled_checks),
    "kill-restart": ("kill_restart.json", coupled_checks.kill_restart),
    "fuzz-exchange": ("fuzz_exchange.json", coupled_checks.fuzz_exchange),
    "wall-at-rest-40": ("ibm.json", immersed_wall.wall_at_rest(immersed_wall.AT_REST_40, 40)),
    "interface-offsets-40": ("ibm.json", immersed_wall.interface_offsets),
    "ibm-grids": ("ibm.json", immersed_wall.ibm_grids),
    "damping-regimes": ("erosion_regimes.json", solid.damping_regimes),
    "ladder-40": ("erosion_law.json", erosion.ladder("law_scene_40")),
    "quasi-static-solvers": ("quasi_static_solvers.json", solid.quasi_static_solvers),
    "ladder-56": ("erosion_law.json", erosion.ladder("law_scene_56")),
    "wall-reference-as-coupled-40": ("wall_reference.json",
                                    reference_walls.wall_reference("as_coupled_40")),
    "wall-reference-offset050-40": ("wall_reference.json",
                                   reference_walls.wall_reference("offset050_40")),
    "wall-reference-every-layer-40": ("wall_reference.json",
                                     reference_walls.wall_reference("every_layer_40")),
    "wall-reference-held2-40": ("wall_reference.json",
                               reference_walls.wall_reference("held2_40")),
    "wall-reference-as-coupled-56": ("wall_reference.json",
                                    reference_walls.wall_reference("as_coupled_56")),
    "body-fitted-grids": ("wall_reference.json",
                         reference_walls.body_fitted_grids("grids_40_56_graded")),
    "wall-ratios-resolved": ("wall_reference.json", reference_walls.wall_ratios(
        ("as_coupled_40_graded", "as_coupled_56_graded", "as_coupled_56"))),
    "wall-ratios-dns": ("wall_reference.json", reference_walls.resolved_ratios(
        ("as_coupled_40_resolved", "as_coupled_56_resolved"))),
    "cost-reduced": ("cost.json", cost.coupled_cost("reduced", per_round=True)),
    "cost-thesis": ("cost.json", cost.coupled_cost("thesis", per_round=False)),
    "solver-settings": ("solver_settings.json", cost.solver_settings),
    "stretch-by-depth": ("stretch_by_depth.json", solid.stretch_by_depth),
    "onset-resolution": ("erosion_study.json", erosion.onset_resolution),
    "erosion-one-factor": ("erosion_study.json", erosion.one_factor),
    "law-runs": ("erosion_study.json", erosion.law_runs),
    "bench-speed-resolution": ("bench/bench.json", bench.speed_chart("resolution")),
    "bench-speed-multidirect": ("bench/bench.json", bench.speed_chart("multidirect")),
    "bench-speed-window": ("bench/bench.json", bench.speed_chart("window")),
    "bench-speed-solid-step": ("bench/bench.json", bench.speed_chart("solid_step")),
    "bench-speed-horizon": ("bench/bench.json", bench.speed_chart("horizon")),
    "bench-recommended": ("bench/bench.json", bench.recommended),
    "peridynamics-checks": ("solid_checks.json", solid.peridynamics_checks),
    "split-damping-checks": ("solid_checks.json", damping.split_damping_checks),
    "stability-maps": ("bench/stability/bench.json", bench.stability_maps),
    "erosion-reduced-si": ("report_erosion_reduced/report.json",
                           report.erosion_reduced("erosion_reduced_s10")),
}


def pages() -> list[Path]:
    """The pages whose blocks this script writes: the results page and each investigation."""
    return [PAGE, *sorted(INVESTIGATIONS.glob("*.md"))]


def rendered(page: str, name: str = PAGE.name) -> str:
    """The page (its text; ``name`` for messages) with every block written from its record.

    Raises
    ------
    KeyError
        A block whose name is not in :data:`BLOCKS`.
    """
    cache: dict[str, dict] = {}
    page_name = name

    def block(match: re.Match) -> str:
        name = match["name"]
        if name not in BLOCKS:
            raise KeyError(f"{page_name}: block {name!r} is not one of {sorted(BLOCKS)}")
        file, render = BLOCKS[name]
        if file not in cache:
            cache[file] = json.loads((RESULTS / file).read_text())
        return f"{match[1]}{render(cache[file])}\n{match[4]}"

    return BLOCK.sub(block, page)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only check that the page is current")
    args = ap.parse_args(argv)
    stale = []
    for path in pages():
        current = path.read_text()
        wanted = rendered(current, path.name)
        if current == wanted:
            continue
        if args.check:
            stale.append(path)
        else:
            path.write_text(wanted)
            print(f"wrote {path}")
    if stale:
        print(f"{', '.join(map(str, stale))}: tables out of date with their records: run "
              "python benchmarks/results_page.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
