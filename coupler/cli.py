"""The ``erosim`` command.

Subcommands
-----------
case   SCENE -o DIR [--np N]         write (or update) the OpenFOAM case of a scene
run    SCENE -o DIR [--np N]         write the case if needed, then run it with progress
stats  DIR [--from T] [--to T] [--json F]  channel statistics, HDF5 + PNG (+ JSON)
save-state DIR [--time T] -o FILE    save a written flow state (.npz) to start other runs from
report RUN_DIR [-o OUT]              the analyses of a coupled run (thesis ch. 5): PNG, JSON, Markdown
law    RUN_DIR [--region R] [-o OUT] the run's erosion law: tau_c, k_d and their errors, a figure
law    RUN_DIR RUN_DIR ... [-o OUT]  one material's law from runs at several flow speeds (a ladder)
similar SCENE [--velocity U0] [-o F] similarity groups; a similar scene at another velocity
wall   SCENE -o DIR [--time T] [--restart]  the plate at rest: its stress over the top wall's, or
       [--reference body-fitted]     over body-fitted walls' through G (two runs of its fluid)
bench  [--quick] [-o DIR]            speed against accuracy, stability maps, scaling: JSON + PNG

Each subcommand parses its arguments and calls the room that does the work: what ``run`` does
with the case on disk (write, update, continue, a restart's changes) is
:func:`coupler.foam.prepare.prepare_case`; unit conversions are :mod:`coupler.scaling`'s.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__

__all__ = ["build_parser", "main"]


def _cmd_case(args: argparse.Namespace) -> int:
    from coupler.foam.case import write_case

    from .scene import load_scene

    scene = load_scene(args.scene)
    out = Path(args.output)
    changed = write_case(scene, out, nranks=args.np, new_initial_fields=args.new_initial)
    print(f"[erosim] case '{scene.name}' in {out}: {scene['domain']['nx']} x "
          f"{scene['domain']['ny']} x {scene['domain']['nz']} = {scene.ncells} cells, "
          f"dx = {scene.cell_size:.5g}, Re = {scene['flow']['reynolds_bulk']:g}")
    for entry in changed:
        print(f"[erosim]   set {entry}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from coupler.foam.prepare import prepare_case
    from coupler.foam.run import run_case

    from .scene import load_scene

    scene = load_scene(args.scene)
    out = Path(args.output)
    nranks = args.np or scene["parallel"]["ranks"]
    prepare_case(scene, out, nranks, restart=args.restart)
    if scene["coupling"]["enabled"]:
        from coupler.coupling import CoupledRun
        from coupler.coupling.history import TIMING

        print(f"[erosim] coupled run: fluid on {nranks} rank(s), solid process, coupler; logs: "
              f"{out / 'log.pimpleFoam'}, {out / 'log.solid'}; history: {out / 'history.h5'}")
        summary = CoupledRun(out, nranks=nranks, restart=args.restart,
                             launch=not args.attach).run(max_windows=args.windows)
        wall = summary.timings
        print(f"[erosim] {summary.windows} windows ({summary.ended_by}), t = "
              f"{summary.fluid_time:.5g} T0, eroded particles {summary.eroded}; wall time "
              f"fluid {wall[TIMING.fluid]:.1f} s, solid {wall[TIMING.solid]:.1f} s, exchange "
              f"{wall[TIMING.exchange]:.1f} s, coupler {wall[TIMING.coupler]:.1f} s")
        return 0
    print(f"[erosim] running pimpleFoam on {nranks} rank(s); log: {out / 'log.pimpleFoam'}")
    run_case(out, nranks=nranks, report_every=args.report_every)
    return 0


def _cmd_similar(args: argparse.Namespace) -> int:
    import tomli_w

    from .scaling import similar_material, similarity_groups
    from .scene import load_scene

    scene = load_scene(args.scene)
    u, s, f = scene["units"], scene["solid"], scene["flow"]

    def groups(units: dict, solid: dict) -> dict[str, float]:
        return similarity_groups(f["reynolds_bulk"], solid["youngs_modulus"], solid["density"],
                                 units["velocity"], units["fluid_density"], units["length"],
                                 solid["fracture_energy"], solid["damping"])

    def show(title: str, units: dict, solid: dict) -> None:
        g = groups(units, solid)
        print(f"{title}: U0 = {units['velocity']:g} m/s, L0 = {units['length']:g} m, "
              f"E = {solid['youngs_modulus']:g} Pa, rho_s = {solid['density']:g} kg/m^3, "
              f"G0 = {solid['fracture_energy']:g} J/m^2, c = {solid['damping']:g} kg/(m^3 s)")
        print("  " + "  ".join(f"{k} = {v:.6g}" for k, v in g.items()))

    show(f"scene {scene.name}", u, s)
    if scene["plate"]["enabled"] and scene["coupling"]["enabled"]:
        from coupler.coupling.lattice import plate_lattice

        lattice = plate_lattice(scene["domain"], scene["plate"], s)
        # the critical stretch s0 ~ sqrt(G0 / (E delta)): the groups fix the solution only
        # on the same lattice in L0, which a similar scene keeps
        print(f"  solid lattice: {lattice.describe()}, horizon "
              f"{s['horizon_ratio'] * lattice.spacing:.4g} L0")
    if args.velocity is None:
        return 0
    new = similar_material(s["youngs_modulus"], s["density"], s["fracture_energy"],
                           s["damping"], u["velocity"], args.velocity,
                           background_damping=s["background_damping"])
    units = {**u, "velocity": new["velocity"]}
    solid = {**s, **{key: new[key] for key in ("youngs_modulus", "fracture_energy", "damping",
                                               "background_damping")}}
    show("similar scene", units, solid)
    if args.output:
        raw = {k: dict(v) for k, v in scene.raw.items()}
        raw.setdefault("units", {}).update(velocity=units["velocity"])
        raw.setdefault("solid", {}).update(youngs_modulus=solid["youngs_modulus"],
                                           fracture_energy=solid["fracture_energy"],
                                           background_damping=solid["background_damping"])
        if s["damping_number"] is None:
            raw["solid"]["damping"] = solid["damping"]
        else:  # the damping stays stated as Phic, which the similar scene keeps
            raw["solid"].pop("damping", None)
            raw["solid"]["damping_number"] = s["damping_number"]
        raw.setdefault("scene", {})["name"] = f"{scene.name}-U0-{args.velocity:g}"
        Path(args.output).write_text(tomli_w.dumps(raw))
        print(f"[erosim] wrote {args.output}")
    return 0


def _cmd_stats(args: argparse.Namespace) -> int:
    from coupler.channel import run_stats

    summary = run_stats(Path(args.case), t_start=args.t_from, t_end=args.t_to,
                        output=Path(args.output) if args.output else None,
                        plots=not args.no_plots)
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2) + "\n")
    return 0


def _cmd_save_state(args: argparse.Namespace) -> int:
    from coupler.foam.flow_state import save_state
    from coupler.foam.times import time_directories

    case = Path(args.case)
    times = time_directories(case)
    if not times:
        raise FileNotFoundError(f"{case} has no written times")
    time_name = args.time or times[-1][1].name
    meta = save_state(case, time_name, Path(args.output))
    print(f"[erosim] saved t = {meta['time']:g} of {case} to {args.output}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import make_report, parse_region

    sectors = tuple(int(v) for v in args.sectors.split(","))
    times = [float(v) for v in args.times.split(",")] if args.times else None
    make_report(Path(args.run_dir), args.output, regions=[parse_region(r) for r in args.region],
                sectors=sectors, times=times)
    return 0


def _cmd_law(args: argparse.Namespace) -> int:
    from .report import parse_region
    from .report.law import run_law

    if len(args.run_dir) > 1:
        return _ladder(args)
    sectors = tuple(int(v) for v in args.sectors.split(","))
    record = run_law(Path(args.run_dir[0]), args.output,
                     regions=[parse_region(r) for r in args.region] or None, sectors=sectors)
    for line in record["lines"]:
        print(f"[erosim law] {line}")
    figure = f" and {record['figure']}" if record["figure"] else " (no region has bins to draw)"
    print(f"[erosim law] wrote {record['json']}{figure}")
    return 0


def _ladder(args: argparse.Namespace) -> int:
    from .report.ladder import ladder_law

    if args.region or args.sectors != "100,30":
        raise SystemExit("erosim law: --region and --sectors fit one run's bins; a ladder of "
                         f"{len(args.run_dir)} runs takes each run's whole plate (give one run "
                         "for its regions)")
    try:
        record = ladder_law(args.run_dir, args.output)
    except ValueError as error:
        raise SystemExit(f"erosim law: {error}") from None
    for line in record["lines"]:
        print(f"[erosim law] {line}")
    print(f"[erosim law] wrote {record['json']} and {record['figure']}")
    return 0


def _cmd_wall(args: argparse.Namespace) -> int:
    from coupler.immersed_wall.at_rest import check_wall

    from .scene import load_scene

    scene = load_scene(args.scene)
    if args.reference in ("body-fitted", "resolved"):
        from coupler.immersed_wall.pair import check_wall_pair

        check_wall_pair(scene, Path(args.output), args.time, args.average_from,
                        args.write_every or 10.0, args.np or scene["parallel"]["ranks"],
                        restart=args.restart, reference=args.reference)
        return 0
    check_wall(scene, Path(args.output), args.time, args.average_from, args.write_every or 1.5,
               args.np or scene["parallel"]["ranks"], restart=args.restart)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    record = Path(args.channel_record) if args.channel_record else None
    if record is not None and not record.is_file():
        raise SystemExit(f"erosim bench: --channel-record {record}: no such file (the rigid "
                         "channel's record, written by benchmarks/bench_channel.py)")
    run_bench(Path(args.output), quick=args.quick,
              parts=args.parts.split(",") if args.parts else None,
              work=Path(args.work) if args.work else None, channel_record=record)
    return 0


def _erosion_arguments(p: argparse.ArgumentParser, folder: str, several: bool = False) -> None:
    """The run folder (``several``: one or more), the output folder (default
    RUN_DIR/``folder``), regions and sectors."""
    if several:
        p.add_argument("run_dir", nargs="+",
                       help="coupled case folder (history.h5; may still be running); several: "
                       "runs of one material at several flow speeds, whose law is fitted "
                       "across them (written to their common folder's law_ladder/)")
    else:
        p.add_argument("run_dir", help="coupled case folder (history.h5; may still be running)")
    p.add_argument("-o", "--output", default=None,
                   help=f"output folder (default RUN_DIR/{folder})")
    p.add_argument("--region", action="append", default=[], metavar="X0,X1,Y0,Y1",
                   help="region for the erosion law, in L0 (channel heights); repeatable "
                   "(default: the region found to erode most evenly)")
    p.add_argument("--sectors", default="100,30", metavar="NX,NY",
                   help="sectors in x, y (default 100,30; at most one per particle column)")


def _parser_case(sub: argparse._SubParsersAction) -> None:
    """``erosim case``: write or update a scene's case."""
    p = sub.add_parser("case", help="write or update the OpenFOAM case of a scene")
    p.add_argument("scene", help="scene TOML file (see workflows/scenes/)")
    p.add_argument("-o", "--output", required=True, help="case folder")
    p.add_argument("--np", type=int, default=None, help="MPI ranks to decompose for")
    p.add_argument("--new-initial", action="store_true",
                   help="rewrite the initial fields in 0/ even if they exist")
    p.set_defaults(func=_cmd_case)


def _parser_wall(sub: argparse._SubParsersAction) -> None:
    """``erosim wall``: the plate at rest against a rigid wall."""
    p = sub.add_parser("wall", help="the scene's plate at rest under its flow: its stress over "
                       "the top wall's with standard errors, the bottom wall's share, the "
                       "interior's flow (wall.json); check the IBM wall of a new grid or forcing")
    p.add_argument("scene", help="scene TOML file with a plate")
    p.add_argument("-o", "--output", required=True, help="case folder")
    p.add_argument("--time", type=float, default=45.0,
                   help="T0 to run (default 45: +- 0.03-0.07 on the ratio at 40 cells)")
    p.add_argument("--average-from", type=float, default=5.0,
                   help="T0 from which the averages start (default 5, from a developed state)")
    p.add_argument("--write-every", type=float, default=None,
                   help="T0 between written times (default 1.5; 10 with --reference "
                   "body-fitted)")
    p.add_argument("--reference", choices=("top-wall", "body-fitted", "resolved"),
                   default="top-wall",
                   help="what the plate's wall is compared with: the same run's rigid top wall "
                   "(default; the two walls' stresses wander apart for tens of T0); "
                   "body-fitted walls through G: the scene's fluid between two such plates "
                   "against the same fluid between body-fitted walls, two runs in DIR/"
                   "two_plates and DIR/body_fitted (G's 1.5 %% takes several hundred T0); or "
                   "'resolved': the two-plate run alone against the resolved wall's G (Moser, "
                   "Kim & Mansour's DNS scaled to the scene's bulk Re), free of the "
                   "body-fitted grid's own error")
    p.add_argument("--np", type=int, default=None, help="MPI ranks (default: [parallel] ranks)")
    p.add_argument("--restart", action="store_true",
                   help="continue the wall run in DIR from its latest checkpoint to a longer "
                   "--time (a longer average)")
    p.set_defaults(func=_cmd_wall)


def _parser_run(sub: argparse._SubParsersAction) -> None:
    """``erosim run``: write the case if needed and run it."""
    p = sub.add_parser("run", help="write the case if needed and run it")
    p.add_argument("scene", help="scene TOML file")
    p.add_argument("-o", "--output", required=True, help="case folder")
    p.add_argument("--np", type=int, default=None, help="MPI ranks (default: [parallel] ranks)")
    p.add_argument("--report-every", type=float, default=5.0,
                   help="seconds between progress lines (default 5)")
    p.add_argument("--restart", action="store_true",
                   help="coupled runs: continue from the latest complete checkpoint")
    p.add_argument("--windows", type=int, default=None,
                   help="coupled runs: stop after this many windows")
    p.add_argument("--attach", action="store_true",
                   help="coupled runs: do not launch the solvers; wait for them to connect "
                   "(they are started by a job script, see workflows/run_coupled.sh)")
    p.set_defaults(func=_cmd_run)


def _parser_similar(sub: argparse._SubParsersAction) -> None:
    """``erosim similar``: similarity groups and a similar scene."""
    p = sub.add_parser("similar", help="similarity groups of a scene; a similar scene at "
                       "another velocity")
    p.add_argument("scene", help="scene TOML file")
    p.add_argument("--velocity", type=float, default=None, help="U0 of the similar scene [m/s]")
    p.add_argument("-o", "--output", default=None, help="write the similar scene here")
    p.set_defaults(func=_cmd_similar)


def _parser_stats(sub: argparse._SubParsersAction) -> None:
    """``erosim stats``: channel statistics of a run."""
    p = sub.add_parser("stats", help="channel statistics of a run (HDF5 and PNG)")
    p.add_argument("case", help="case folder")
    p.add_argument("--from", dest="t_from", type=float, default=None,
                   help="start of the averaging window (default: second half of the run)")
    p.add_argument("--to", dest="t_to", type=float, default=None, help="end of the window")
    p.add_argument("-o", "--output", default=None,
                   help="HDF5 file (default DIR/postProcessing/erosim_stats/stats.h5)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", default=None, help="also write the summary to this JSON file")
    p.set_defaults(func=_cmd_stats)


def _parser_save_state(sub: argparse._SubParsersAction) -> None:
    """``erosim save-state``: a written flow state as .npz."""
    p = sub.add_parser("save-state", help="save a written flow state as .npz")
    p.add_argument("case", help="case folder")
    p.add_argument("--time", default=None, help="time folder name (default: the latest)")
    p.add_argument("-o", "--output", required=True, help=".npz file to write")
    p.set_defaults(func=_cmd_save_state)


def _parser_report(sub: argparse._SubParsersAction) -> None:
    """``erosim report``: the analyses of a coupled run."""
    p = sub.add_parser("report", help="analyses of a coupled run: figures, JSON, report.md")
    _erosion_arguments(p, "report")
    p.add_argument("--times", default=None, metavar="T1,T2,...",
                   help="times [s] since the solid started for the damage maps")
    p.set_defaults(func=_cmd_report)


def _parser_law(sub: argparse._SubParsersAction) -> None:
    """``erosim law``: the erosion law of one run or of a ladder."""
    p = sub.add_parser("law", help="the run's erosion law v_er = k_d (tau - tau_c): one line "
                       "per region, law.png and law.json")
    _erosion_arguments(p, "law", several=True)
    p.set_defaults(func=_cmd_law)


def _parser_bench(sub: argparse._SubParsersAction) -> None:
    """``erosim bench``: speed against accuracy, stability maps, scaling."""
    p = sub.add_parser("bench", help="speed against accuracy, stability maps and scaling "
                       "(JSON, PNG, summary.md)")
    p.add_argument("--quick", action="store_true",
                   help="reduced resolution: every chart in under 15 minutes on 2 cores")
    p.add_argument("-o", "--output", default="bench", help="output folder (default ./bench)")
    p.add_argument("--parts", default=None, metavar="A,B,...",
                   help="run only these parts (default all; see coupler.bench.PARTS)")
    p.add_argument("--work", default=None,
                   help="keep the cases in this folder (default: a temporary one, removed)")
    p.add_argument("--channel-record", default=None, metavar="FILE",
                   help="the turbulent rigid channel's record (benchmarks/results/"
                   "channel_re4500.json, from benchmarks/bench_channel.py): drawn as one point "
                   "beside the resolution part's laminar ones")
    p.set_defaults(func=_cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="erosim", description="Turbulent-flow wall erosion: OpenFOAM DNS, immersed "
        "boundary, bond-based peridynamics.")
    parser.add_argument("--version", action="version", version=f"erosim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_parser_case, _parser_wall, _parser_run, _parser_similar, _parser_stats,
                _parser_save_state, _parser_report, _parser_law, _parser_bench):
        add(sub)
    return parser


def _interrupt_on_terminate() -> None:
    """SIGTERM (a batch scheduler's time limit, ``kill``) and SIGINT stop a run as Ctrl-C does.

    A job started in the background of a non-interactive shell inherits an ignored SIGINT; both
    signals are (re)installed so that the solvers are stopped and everything written is kept.
    """
    import signal

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, interrupt)
    signal.signal(signal.SIGINT, interrupt)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``erosim`` console command."""
    from coupler.exchange.protocol import ProtocolError
    from coupler.foam.run import FoamError

    from .scene import SceneError

    args = build_parser().parse_args(argv)
    _interrupt_on_terminate()
    try:
        return args.func(args)
    except SceneError as exc:
        print(f"erosim: scene error: {exc}", file=sys.stderr)
        return 2
    except (FoamError, FileNotFoundError, ValueError, ProtocolError, RuntimeError) as exc:
        print(f"erosim: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("erosim: interrupted; everything written so far is kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
