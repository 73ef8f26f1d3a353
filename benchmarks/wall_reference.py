"""The immersed wall against the body-fitted wall through G, in turbulent flow (issue: the
immersed wall's reference).

Two runs of one fluid (bulk Re 4500, the plate scenes' box 1.25 x 0.625 and fluid height 1, 40
cells per height): ``channel_re4500_two_plates.toml``, a rigid immersed plate on each wall,
and ``channel_re4500_plate_box.toml``, the body-fitted channel of the same fluid. Their mean
pressure gradients' ratio is the immersed walls' stress over the body-fitted walls'
(``coupler.immersed_wall.gradient``), with each G's standard error from its autocorrelation.

Commands:

- ``python benchmarks/wall_reference.py state``: writes the runs' start,
  ``workflows/states/channel_re4500_above_plate.npz``, the 40 cell layers above the plate of
  ``channel_re4500_plate_reduced.npz`` (the developed flow over the plate at rest), a state of
  the fluid alone that both runs take.
- ``erosim run workflows/scenes/channel_re4500_plate_box.toml -o runs/plate_box --np 2`` and
  ``erosim run workflows/scenes/channel_re4500_two_plates.toml -o runs/two_plates --np 2``;
  both continue from their latest written time when run again (in pieces).
- ``python benchmarks/wall_reference.py compare runs/two_plates runs/plate_box --from 20``:
  prints the ratio and writes the record ``--name`` (default ``plates_40``) into
  ``benchmarks/results/wall_reference.json`` with each run's span, cost and command, and,
  where the immersed run kept 4 or more written times after ``--from``, the fluid's plane-mean
  velocity per cell layer inside its plates (``interior_layers``).
- ``python benchmarks/wall_reference.py layers RUN --from 20``: prints that last alone.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.channel.errors import StatsError
from coupler.foam.records import solver_logs
from coupler.immersed_wall.gradient import TARGET, gradient_ratio, interior_layers
from coupler.immersed_wall.pair import fluid_above_plate

STATES = ROOT / "workflows" / "states"
SOURCE = STATES / "channel_re4500_plate_reduced.npz"
STATE = STATES / "channel_re4500_above_plate.npz"
OUT = ROOT / "benchmarks" / "results" / "wall_reference.json"
PLATE_LAYERS = 5  # the reduced plate: 0.125 in cells of 0.025


def make_state(source: Path = SOURCE, out: Path = STATE) -> dict:
    """The cell layers of ``source`` above its plate as a state of the fluid alone."""
    return fluid_above_plate(source, PLATE_LAYERS, out)


def _solver_seconds(case: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of the solver over the case's logs: OpenFOAM's last ClockTime and
    ExecutionTime (the master rank's CPU time) of each. The CPU time times the ranks is the
    cost: it does not count the time the run waited for cores it shared or was paused."""
    wall = cpu = 0.0
    for _, log in solver_logs(case):
        times = re.findall(r"^ExecutionTime = (\S+) s\s+ClockTime = (\S+) s",
                           log.read_text(errors="replace"), re.MULTILINE)
        if times:
            cpu += float(times[-1][0])
            wall += float(times[-1][1])
    return wall, cpu


def compare(immersed: Path, body_fitted: Path, t_from: float, name: str) -> dict:
    out = gradient_ratio(immersed, body_fitted, t_from)
    record = {"ratio": out["ratio"], "standard_error": out["standard_error"],
              "from_T0": t_from, "target_standard_error": TARGET, "runs": {}}
    for key, case in (("immersed", immersed), ("body_fitted", body_fitted)):
        stats = out[key]
        info = json.loads((case / "erosim_case.json").read_text())
        (wall, cpu), ranks = _solver_seconds(case), int(info.get("ranks") or 1)
        # a case written from a dict (a test, erosim wall --reference) names no scene file
        scene = (f"workflows/scenes/{Path(info['scene_file']).name}" if info.get("scene_file")
                 else info["scene_name"])
        record["runs"][key] = {
            **stats, "scene": scene, "ranks": ranks,
            "command": f"erosim run {scene} -o {case} --np {ranks}",
            "wall_s": wall, "cpu_s": cpu, "core_hours": cpu * ranks / 3600.0}
        print(f"{key}: G = {stats['mean']:.5g} +- {stats['standard_error']:.2g} "
              f"({100 * stats['relative_error']:.2f} %) over {stats['span'][0]:.4g}-"
              f"{stats['span'][1]:.4g} T0; sd {100 * stats['sd'] / stats['mean']:.1f} %, "
              f"integral time {stats['integral_time']:.3g} T0, {100 * TARGET:g} % in "
              f"{stats['time_for_target']:.0f} T0; {cpu * ranks / 3600:.2f} core-hours")
    print(f"G immersed / G body-fitted = {out['ratio']:.4f} +- {out['standard_error']:.4f}")
    try:
        record["interior_layers"] = layers(immersed, t_from)
    except StatsError as error:
        print(f"no interior layers: {error}")
    store = json.loads(OUT.read_text()) if OUT.is_file() else {
        "what": "the immersed walls' stress over the body-fitted walls' through G",
        "records": {}}
    store["records"][name] = record
    OUT.write_text(json.dumps(store, indent=1) + "\n")
    print(f"wrote {OUT} ({name})")
    return record


def layers(case: Path, t_from: float) -> dict:
    out = interior_layers(case, t_from)
    print(f"{case}: plane-mean u / U_b inside the plates at {len(out['times'])} written times, "
          "from the face down: " + ", ".join(
              f"{m:+.4f} +- {e:.4f}" for m, e in zip(out["mean"], out["standard_error"])))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    sub.add_parser("state", help="write the runs' start state")
    cmp_ = sub.add_parser("compare", help="G of the two runs, their ratio, the record")
    cmp_.add_argument("immersed", type=Path)
    cmp_.add_argument("body_fitted", type=Path)
    cmp_.add_argument("--from", dest="t_from", type=float, default=20.0,
                      help="T0 from which the averages start (default 20)")
    cmp_.add_argument("--name", default="plates_40")
    lay = sub.add_parser("layers", help="the fluid inside a two-plate run's plates, per layer")
    lay.add_argument("case", type=Path)
    lay.add_argument("--from", dest="t_from", type=float, default=20.0)
    args = ap.parse_args(argv)
    if args.what == "state":
        meta = make_state()
        print(f"wrote {STATE}: {meta['nx']} x {meta['ny']} x {meta['nz']} cells, "
              f"{meta['lx']} x {meta['ly']} x {meta['lz']}")
        return 0
    if args.what == "layers":
        layers(args.case, args.t_from)
        return 0
    compare(args.immersed, args.body_fitted, args.t_from, args.name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
