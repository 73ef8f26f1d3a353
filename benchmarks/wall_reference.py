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
  the fluid alone that both runs take; and its 56-cell twin ``channel_re4500_above_plate_56.npz``
  (from ``channel_re4500_plate_reduced_56.npz``) for the ``_56`` scenes.
- ``erosim run workflows/scenes/channel_re4500_plate_box.toml -o runs/plate_box --np 2`` and
  ``erosim run workflows/scenes/channel_re4500_two_plates.toml -o runs/two_plates --np 2``;
  both continue from their latest written time when run again (in pieces).
- ``python benchmarks/wall_reference.py compare runs/two_plates runs/plate_box --from 20``:
  prints the ratio and writes the record ``--name`` (default ``plates_40``) into
  ``benchmarks/results/wall_reference.json`` with each run's span, cost and command, and,
  where the immersed run kept 4 or more written times after ``--from``, the fluid's plane-mean
  velocity per cell layer inside its plates (``interior_layers``).
- ``python benchmarks/wall_reference.py layers RUN --from 20``: prints that last alone.

Runs longer than a sitting go in pieces kept in the repository
(``benchmarks/results/wall_series/``, :mod:`coupler.immersed_wall.series`), since a run's folder
does not outlive its machine:

- ``keep RUN --name NAME``: the run's G (sampled every 0.05 T0) as ``NAME.npz`` and its latest
  written state as ``NAME_state.npz``;
- ``continue NAME -o RUN2 --to T [--np N]``: the next piece, the run's scene from the kept
  state to T0 = T of the whole series; then ``keep RUN2 --name NAME --continues`` joins it on;
- ``compare`` takes a kept series wherever it takes a run, and ``record:NAME`` for the
  body-fitted run of an earlier record (its statistics as recorded).

``compare RUN resolved`` takes the resolved wall's G for the reference (:func:`coupler.channel.reference.resolved_wall_gradient`:
the DNS's wall stress at the run's bulk Re, no statistical error): the immersed walls' stress
over a rigid wall's without the body-fitted grid's own error. The record keeps the reference's
systematic uncertainty, the difference to Pope's fit of Re_tau(Re_b).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.channel.errors import StatsError
from coupler.channel.reference import resolved_wall_gradient
from coupler.foam.records import solver_logs
from coupler.foam.times import time_directories
from coupler.immersed_wall.gradient import (
    TARGET,
    gradient_statistics,
    interior_layers,
    ratio_of,
    resolved_wall_statistics,
)
from coupler.immersed_wall.pair import fluid_above_plate
from coupler.immersed_wall.series import keep_piece, load_piece, state_path
from coupler.scene import load_scene, scene_from_dict

STATES = ROOT / "workflows" / "states"
SOURCE = STATES / "channel_re4500_plate_reduced.npz"
STATE = STATES / "channel_re4500_above_plate.npz"
#: the same on the 56-cell scenes' grid (their plate: 7 cells)
SOURCE_56, STATE_56 = (STATES / "channel_re4500_plate_reduced_56.npz",
                       STATES / "channel_re4500_above_plate_56.npz")
OUT = ROOT / "benchmarks" / "results" / "wall_reference.json"
SERIES = ROOT / "benchmarks" / "results" / "wall_series"  # runs kept in pieces
PLATE_LAYERS = 5  # the reduced plate: 0.125 in cells of 0.025


def make_state(source: Path = SOURCE, out: Path = STATE, layers: int = PLATE_LAYERS) -> dict:
    """The cell layers of ``source`` above its plate as a state of the fluid alone."""
    return fluid_above_plate(source, layers, out)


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


def _run_record(source: Path) -> dict:
    """What a record says of a run: its scene, ranks, command(s) and cost, from its case
    folder or from the pieces of its kept series."""
    if source.suffix == ".npz":
        pieces = load_piece(source)[2]["pieces"]
        cpu = sum(p["cpu_s"] * p["ranks"] for p in pieces)
        return {"scene": pieces[0]["scene"], "ranks": pieces[-1]["ranks"], "kept": str(source),
                "command": "; ".join(p["command"] for p in pieces), "pieces": pieces,
                "wall_s": sum(p["wall_s"] for p in pieces), "cpu_s": cpu / pieces[-1]["ranks"],
                "core_hours": cpu / 3600.0}
    info = json.loads((source / "erosim_case.json").read_text())
    (wall, cpu), ranks = _solver_seconds(source), int(info.get("ranks") or 1)
    # a case written from a dict (a test, erosim wall --reference) names no scene file
    scene = (f"workflows/scenes/{Path(info['scene_file']).name}" if info.get("scene_file")
             else info["scene_name"])
    return {"scene": scene, "ranks": ranks, "command": f"erosim run {scene} -o {source} --np {ranks}",
            "wall_s": wall, "cpu_s": cpu, "core_hours": cpu * ranks / 3600.0}


def _relative(path: str | Path) -> str:
    """``path`` relative to the repository where it lies in it (a kept series), else as given."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def _recorded(reference: str, key: str = "body_fitted") -> dict:
    """The ``key`` run (body_fitted or immersed) of the record ``record:NAME`` in
    wall_reference.json."""
    name = reference.split(":", 1)[1]
    records = json.loads(OUT.read_text())["records"]
    if name not in records:
        raise SystemExit(f"{reference}: no record {name!r} in {OUT} (there: {', '.join(records)})")
    return {**records[name]["runs"][key], "recorded_in": name}


#: compare's reference for the resolved wall's G (the DNS's, :func:`coupler.channel.reference.resolved_wall_gradient`)
RESOLVED = "resolved"


def _run(source: str, key: str, t_from: float) -> dict:
    """A run's G statistics and record from its case, its kept series or ``record:NAME``."""
    if source.startswith("record:"):
        return _recorded(source, key)
    return {**gradient_statistics(Path(source), t_from), **_run_record(Path(source))}


def _resolved_run(immersed: dict, source: str) -> dict:
    """The resolved wall as compare's reference run, at the immersed run's bulk Re."""
    scene = (load_scene(ROOT / immersed["scene"]) if source.startswith("record:")
             else _scene_of(Path(source)))
    try:
        return resolved_wall_statistics(scene["flow"]["reynolds_bulk"], immersed["fluid_height"])
    except StatsError as error:
        raise SystemExit(f"{source}: {error}") from None


def compare(immersed: str, body_fitted: str, t_from: float, name: str,
            layers_from: Path | None = None) -> dict:
    """G of ``immersed`` over G of ``body_fitted`` (each a run, a kept series, or
    ``record:NAME``, that run of an earlier record), the record ``name``."""
    runs = {"immersed": _run(str(immersed), "immersed", t_from)}
    runs["body_fitted"] = (_resolved_run(runs["immersed"], str(immersed))
                           if body_fitted == RESOLVED else
                           _run(body_fitted, "body_fitted", t_from))
    a, b = runs["immersed"], runs["body_fitted"]
    immersed = Path(immersed)
    out = ratio_of(a, b)
    for run in runs.values():
        run["case"] = _relative(run["case"])
    record = {"ratio": out["ratio"], "standard_error": out["standard_error"],
              "from_T0": t_from, "target_standard_error": TARGET, "runs": runs,
              "command": "python benchmarks/wall_reference.py compare "
                         + " ".join(s if s.startswith("record:") or s == RESOLVED
                                    else _relative(s)
                                    for s in (str(immersed), body_fitted))
                         + f" --from {t_from:g} --name {name}"
                         + (f" --layers {layers_from}" if layers_from else "")}
    for key, run in runs.items():
        if run["span"] is None:
            print(f"{key}: G = {run['mean']:.5g}, {run['scene']}; systematic "
                  f"{100 * run['systematic']:+.2f} % (Pope's fit)")
            continue
        print(f"{key}: G = {run['mean']:.5g} +- {run['standard_error']:.2g} "
              f"({100 * run['relative_error']:.2f} %) over {run['span'][0]:.4g}-"
              f"{run['span'][1]:.4g} T0; sd {100 * run['sd'] / run['mean']:.1f} %, "
              f"integral time {run['integral_time']:.3g} T0, {100 * TARGET:g} % in "
              f"{run['time_for_target']:.0f} T0; {run['core_hours']:.2f} core-hours")
    print(f"G immersed / G {'resolved wall' if body_fitted == RESOLVED else 'body-fitted'} = "
          f"{out['ratio']:.4f} +- {out['standard_error']:.4f}")
    inside = layers_from or (immersed if immersed.is_dir() else None)
    if inside is not None:
        try:
            record["interior_layers"] = layers(inside, t_from)
        except StatsError as error:
            print(f"no interior layers: {error}")
    store = json.loads(OUT.read_text()) if OUT.is_file() else {
        "what": "the immersed walls' stress over the body-fitted walls' through G",
        "records": {}}
    store["records"][name] = record
    OUT.write_text(json.dumps(store, indent=1) + "\n")
    print(f"wrote {OUT} ({name})")
    return record


def keep(case: Path, name: str, continues: bool) -> dict:
    """Keep the run ``case`` as SERIES/NAME.npz and its latest state (``continues``: after
    the series already kept under that name, which the run continued)."""
    out = SERIES / f"{name}.npz"
    if continues and not out.is_file():
        raise SystemExit(f"--continues: no kept series {out} to continue")
    if not continues and out.is_file():
        raise SystemExit(f"{out} exists: --continues if {case} continued it, or another --name")
    run = _run_record(case)
    if continues:  # the piece ran from the kept state (wall_reference.py continue)
        # to its latest written time, where it is kept (a piece stopped early says so)
        end = time_directories(case)[-1][0]
        run["command"] = (f"python benchmarks/wall_reference.py continue {name} -o {case} "
                          f"--to {load_piece(out)[2]['state_time'] + end:g} "
                          f"--np {run['ranks']}")
    meta = keep_piece(case, out, run, after=out if continues else None)
    print(f"kept {case} as {out} ({meta['pieces'][-1]['span'][0]:.4g}-"
          f"{meta['pieces'][-1]['span'][1]:.4g} T0, {len(meta['pieces'])} piece(s)) and its "
          f"state at t = {meta['state_time']:.4g} as {state_path(out)}")
    return meta


def continue_run(name: str, case: Path, until: float, nranks: int) -> None:
    """Run the next piece of the series kept as ``name`` in ``case``: its scene from the kept
    state, to ``until`` T0 of the whole series."""
    from coupler.foam.prepare import prepare_case
    from coupler.foam.run import run_case

    series = SERIES / f"{name}.npz"
    meta = load_piece(series)[2]
    values = copy.deepcopy(meta["scene_values"])
    if until <= meta["state_time"]:
        raise SystemExit(f"--to {until:g}: the kept state is at {meta['state_time']:.4g} already")
    every = values["time"]["write_interval"]
    steps = (until - meta["state_time"]) / every
    if abs(steps - round(steps)) > 1e-6:
        raise SystemExit(f"--to {until:g}: the piece from t = {meta['state_time']:.4g} would end "
                         f"between two written times (every {every:g}): its end could not be "
                         "kept")
    values["flow"].update(initial="state", initial_state=str(state_path(series).resolve()))
    values["time"]["end_time"] = until - meta["state_time"]
    piece = scene_from_dict(values, source=ROOT / "workflows" / "scenes" / "kept.toml")
    print(f"{name}: {piece.name} from its state at t = {meta['state_time']:.4g} to {until:g} "
          f"in {case}; then: python benchmarks/wall_reference.py keep {case} --name {name} "
          "--continues")
    prepare_case(piece, case, nranks)
    run_case(case, nranks=nranks)


def _scene_of(source: Path):
    """The scene of a run (its case folder) or of a kept series."""
    values = (load_piece(source)[2]["scene_values"] if source.suffix == ".npz" else
              json.loads((source / "erosim_case.json").read_text())["scene"])
    return scene_from_dict(values, check_files=False)


def wall_cell_plus(scene, g: float) -> float:
    """The wall cell's height in wall units of G (u_tau^2 = G H / 2)."""
    faces = scene.z_faces
    return float((faces[1] - faces[0]) * math.sqrt(g * (faces[-1] - faces[0]) / 2) / scene.nu)


def gradients(cases: list[Path], t_from: float, name: str) -> dict:
    """G of body-fitted channels of one fluid on several grids against the resolved wall's
    (:func:`coupler.channel.reference.resolved_wall_gradient`): the record ``name`` of wall_reference.json's ``body_fitted``."""
    rows = []
    for case in cases:
        if str(case).startswith("record:"):
            stats = _recorded(str(case))
        else:
            stats = {**gradient_statistics(case, t_from), **_run_record(case)}
            stats["case"] = _relative(stats["case"])
        rows.append(stats)
    scenes = [load_scene(ROOT / row["scene"]) if str(c).startswith("record:") else _scene_of(c)
              for c, row in zip(cases, rows)]
    reynolds = {s["flow"]["reynolds_bulk"] for s in scenes}
    if len(reynolds) != 1:
        raise SystemExit(f"gradients: give runs of one bulk Re (found {sorted(reynolds)})")
    dns = resolved_wall_gradient(reynolds.pop())
    for row, scene in zip(rows, scenes):
        row["over_dns"] = row["mean"] / dns["G"]
        row["wall_cell_plus"] = wall_cell_plus(scene, row["mean"])
        print(f"{row['scene']}: G = {row['mean']:.5g} +- {100 * row['relative_error']:.2f} % "
              f"over {row['span'][0]:.4g}-{row['span'][1]:.4g} T0, {row['over_dns']:.3f} of the "
              f"resolved wall's {dns['G']:.5g} (Re_tau {dns['re_tau']:.1f})")
    record = {"dns": dns, "runs": rows, "from_T0": t_from,
              "command": "python benchmarks/wall_reference.py gradients "
                         + " ".join(str(c) if str(c).startswith("record:") else _relative(c)
                                    for c in cases) + f" --from {t_from:g} --name {name}"}
    store = json.loads(OUT.read_text())
    store.setdefault("body_fitted", {})[name] = record
    OUT.write_text(json.dumps(store, indent=1) + "\n")
    print(f"wrote {OUT} (body_fitted.{name})")
    return record


def figure(grids: str, immersed: list[str], out: Path) -> Path:
    """G over the resolved wall's against the grid: the body-fitted channels of the record
    ``body_fitted.<grids>`` by their wall cell, the immersed walls of the records ``immersed``
    by their cell, in wall units of the resolved wall (u_tau from its G)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    store = json.loads(OUT.read_text())
    record = store["body_fitted"][grids]
    dns = record["dns"]
    plus = math.sqrt(dns["G"] / 2) * dns["reynolds_bulk"]  # one length unit in wall units
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.axhspan(0.98, 1.02, color="0.9", label="resolved wall (MKM, Re^0.88), +- 2 %")
    ax.axhline(1.0, color="0.5", lw=0.8)
    rows = record["runs"]
    ax.errorbar([r["wall_cell_plus"] * plus / math.sqrt(r["mean"] / 2) / dns["reynolds_bulk"]
                 for r in rows], [r["over_dns"] for r in rows],
                yerr=[r["over_dns"] * r["relative_error"] for r in rows], fmt="s-",
                color="tab:blue", capsize=3, label="body-fitted walls (wall cell)")
    for name in immersed:
        r = store["records"][name]["runs"]["immersed"]
        # drawn 0.08 to the right of their cell, clear of a body-fitted point on it
        ax.errorbar([load_scene(ROOT / r["scene"]).cell_size * plus + 0.08],
                    [r["mean"] / dns["G"]],
                    yerr=[r["mean"] / dns["G"] * r["relative_error"]], fmt="o", capsize=3,
                    label=f"immersed: {name}")
    ax.set_xlabel("cell height at the wall, in wall units of the resolved wall (u_tau from its G)")
    ax.set_ylabel("G / G of the resolved wall (bulk Re 4500)")
    ax.legend(fontsize=7)
    ax.set_title("two walls' stress through G against the grid", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"wrote {out}")
    return out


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
    cmp_.add_argument("immersed", help="the two-plate run, its kept series, or record:NAME")
    cmp_.add_argument("body_fitted", help="the body-fitted run, its kept series, "
                      "record:NAME (the body-fitted run of an earlier record), or 'resolved' "
                      "(the resolved wall's G from the DNS)")
    cmp_.add_argument("--from", dest="t_from", type=float, default=20.0,
                      help="T0 from which the averages start (default 20)")
    cmp_.add_argument("--name", default="plates_40")
    cmp_.add_argument("--layers", type=Path, default=None,
                      help="the two-plate case whose interior to record (default: the "
                      "immersed run where it is a case)")
    lay = sub.add_parser("layers", help="the fluid inside a two-plate run's plates, per layer")
    lay.add_argument("case", type=Path)
    lay.add_argument("--from", dest="t_from", type=float, default=20.0)
    kp = sub.add_parser("keep", help="keep a run's G and latest state in the repository")
    kp.add_argument("case", type=Path)
    kp.add_argument("--name", required=True)
    kp.add_argument("--continues", action="store_true",
                    help="the run continued the series kept under --name")
    grads = sub.add_parser("gradients", help="body-fitted channels' G against the resolved "
                           "wall's (Moser, Kim & Mansour's Re_tau scaled as Re^0.88)")
    grads.add_argument("cases", nargs="+", help="runs, kept series or record:NAME")
    grads.add_argument("--from", dest="t_from", type=float, default=20.0)
    grads.add_argument("--name", default="grids_40_56_graded")
    fig = sub.add_parser("figure", help="G over the resolved wall's against the grid (PNG)")
    fig.add_argument("--grids", default="grids_40_56_graded", help="a gradients record")
    fig.add_argument("--immersed", nargs="+", default=["as_coupled_40"],
                     help="compare records whose immersed walls to draw")
    fig.add_argument("-o", "--output", type=Path,
                     default=ROOT / "benchmarks" / "results" / "wall_reference_grids.png")
    cont = sub.add_parser("continue", help="run the next piece of a kept series")
    cont.add_argument("name")
    cont.add_argument("-o", "--output", type=Path, required=True, help="the piece's case")
    cont.add_argument("--to", dest="until", type=float, required=True,
                      help="the series' time [T0] the piece runs to")
    cont.add_argument("--np", dest="nranks", type=int, default=1)
    args = ap.parse_args(argv)
    if args.what == "state":
        for source, out, layers in ((SOURCE, STATE, PLATE_LAYERS), (SOURCE_56, STATE_56, 7)):
            meta = make_state(source, out, layers)
            print(f"wrote {out}: {meta['nx']} x {meta['ny']} x {meta['nz']} cells, "
                  f"{meta['lx']} x {meta['ly']} x {meta['lz']}")
    elif args.what == "layers":
        layers(args.case, args.t_from)
    elif args.what == "keep":
        keep(args.case, args.name, args.continues)
    elif args.what == "gradients":
        gradients([c if c.startswith("record:") else Path(c) for c in args.cases], args.t_from,
                  args.name)
    elif args.what == "figure":
        figure(args.grids, args.immersed, args.output)
    elif args.what == "continue":
        continue_run(args.name, args.output, args.until, args.nranks)
    else:
        compare(args.immersed, args.body_fitted, args.t_from, args.name, args.layers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
