"""The erosion-onset study's records: one per coupled run, against the thesis's milestones.

Each record says what the case is (fluid cells per channel height, solid layers through the
plate, forcing marker layers, how the loads start, window steps, the solid's material) and what
it did, in the thesis's clock (seconds since the solid started): the first broken bond, the
first detachment, the time from it to 1000 eroded; where the first 100 detached particles sat
(layers from the top); the plate's streamwise drag over the rigid top wall's stress, intact
and before the first detachment, with its standard error (a lower bound over spans of a few
T0: the wall stresses of this box stay correlated for 3-5 T0); the wall time of its windows
(the set-up left out) and the core-hours.

    .venv/bin/python benchmarks/erosion_study.py [RUN ...] [--output FILE] [--figure PNG]
    .venv/bin/python benchmarks/erosion_study.py --law CASE [CASE ...] [--report REPORT_JSON]
    .venv/bin/python benchmarks/erosion_study.py --ladder CASE CASE ... [--name NAME]

A RUN is the work folder of ``benchmarks/bench_nonmatching.py`` (its ``window_steps_*``
folders) or a coupled case folder (with ``history.h5``); records of earlier studies in FILE
are kept unless a RUN replaces them (same name); with no RUN the figure is redrawn from FILE.
Writes ``benchmarks/results/erosion_study.json`` and its figure ``erosion_study.png``: the
first broken bond and the first detachment against the fluid's cells per height, one series per
kind of case (lattice, start, forcing layers, material), the thesis's values marked at its 96
cells, and the intact stress ratio with its standard error.

``--law CASE ...`` writes ``benchmarks/results/erosion_law.json`` instead, one record per run
(a run's record replaces the one of its name, the others are kept): its erosion law as ``erosim
report`` fitted it (``CASE/report/report.json`` unless ``--report``): per region tau_c and k_d with their standard errors, the time bins used
and whether the fit determines the law (k_d above zero by two standard errors, tau_c's relative
standard error under 50 %), the run's milestones, its windows' wall time and core-hours, and
the thesis's values. ``--ladder CASE ...`` adds (or replaces, by ``--name``) a ladder record
in the same file: one material's law from runs at several flow speeds, as ``erosim law CASE
CASE ...`` fits it (:mod:`coupler.report.ladder`), with the runs' core-hours summed.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections import Counter
from pathlib import Path

import h5py

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_nonmatching import summarise

from coupler import thesis
from coupler.report.erosion import determination

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "erosion_study.json"

#: The thesis's Table 4.1 scene: milestones in seconds since the solid started (its 5.9).
THESIS = {"first_broken_bond_s": thesis.FIRST_BROKEN_BOND_S,
          "first_detachment_s": thesis.FIRST_DETACHMENT_S,
          "first_detachment_to_1000_eroded_s": thesis.DETACHMENT_TO_1000_ERODED_S,
          "stress_ratio_before_rupture": thesis.STRESS_RATIO_BEFORE_RUPTURE,
          "where": thesis.WHERE_IT_ERODES, "cells_per_height": thesis.CELLS_PER_HEIGHT,
          "solid_layers": thesis.SOLID_LAYERS}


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
    start_t0 = s["coupling_began_T0"]

    def since_solid(t: float | None) -> float | None:
        return None if t is None or start_t0 is None else (t - start_t0) * t0

    first, k1000 = course["first_detachment_T0"], course["eroded_1000_T0"]
    cells = round(domain["nx"] / domain["lx"])
    plate_cells = round(plate["height"] * cells)
    layers = int(plate.get("solid_layers") or plate_cells)
    ramp = int(coupling.get("load_ramp_windows", 0))
    return {
        "name": (f"{case.parent.parent.name}/{case.parent.name}" if case.name == "case"
                 else case.name),  # bench_nonmatching's WORK/window_steps_N/case, or a run
        "case": {"cells_per_height": cells,
                 "solid_layers": f"{layers} + 2",
                 "solid_lattice": "the fluid's" if layers == plate_cells else "finer",
                 "forcing_layers": coupling["marker_layers"],
                 "start": f"loads ramped over {ramp} windows" if ramp else "sudden release",
                 "window_steps": coupling["window_steps"],
                 "youngs_modulus_Pa": solid["youngs_modulus"],
                 "fracture_energy_J_m2": solid["fracture_energy"],
                 "damping": solid["damping"],
                 "damping_number": solid.get("damping_number"),
                 "velocity_m_s": scene["units"]["velocity"],
                 "box_L0": [domain["lx"], domain["ly"]]},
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


LAW = ROOT / "benchmarks" / "results" / "erosion_law.json"
#: The thesis's law (its eq. 5.12) and shear strength (5.8).
THESIS_LAW = {"tau_c_Pa": thesis.TAU_C[0], "tau_c_se_Pa": thesis.TAU_C[1],
              "k_d_m2s_per_kg": thesis.K_D[0], "k_d_se_m2s_per_kg": thesis.K_D[1],
              "tau_star_Pa": thesis.SHEAR_STRENGTH_PA}


def law(case: Path, report: Path) -> dict:
    """The erosion law of one run from its report, with what decides whether it is one."""
    rep = json.loads(report.read_text())
    erosion, run = rep["erosion"], rep["run"]
    regions = []
    for reg in erosion.get("regions", []):
        fit = reg.get("fit")
        entry = {"region": reg["region"], "source": reg["source"], "sectors": reg["sectors"],
                 "depth_last_m": reg.get("depth_last_m"), "bins": reg.get("bins"),
                 "bins_eroding_with_stress": reg.get("bins_eroding_with_stress")}
        if fit:
            rel = abs(fit["tau_c_se"] / fit["tau_c"]) if fit["tau_c"] else float("inf")
            entry.update({k: fit[k] for k in ("tau_c", "tau_c_se", "k_d", "k_d_se")},
                         tau_c_relative_se=rel, determined=determination(fit) is None)
        else:
            entry["determined"] = False
        entry["why_not"] = reg.get("skipped") or reg.get("verdict")
        regions.append(entry)
    wall_s, core_hours = _core_hours(case)
    return {"name": case.name,
            "command": f"python benchmarks/erosion_study.py --law {case} --report {report}",
            "run": {k: run.get(k) for k in ("scene", "windows", "coupled_windows",
                                            "first_broken_bond_t_solid_s",
                                            "first_detachment_t_solid_s",
                                            "t_1000_eroded_after_first_s", "t_solid_last_s",
                                            "eroded_particles", "free_particles",
                                            "bonds_broken")},
            "regions": regions,
            "determined": any(r["determined"] for r in regions),
            "wall_s_windows": wall_s, "core_hours": core_hours}


def _core_hours(case: Path) -> tuple[float, float]:
    """The wall time of a run's windows [s] and its core-hours (at least 2 cores)."""
    with h5py.File(case / "history.h5") as h:
        wall_s = float(h["windows/timing"][:].sum())
    ranks = int(json.loads((case / "erosim_case.json").read_text()).get("ranks", 1))
    return wall_s, wall_s * max(ranks, 2) / 3600.0


def ladder(cases: list[Path], name: str) -> dict:
    """The ladder record of runs of one material at several flow speeds."""
    from coupler.report.ladder import ladder_law

    rec = ladder_law(cases)
    figure = OUT.parent / f"erosion_ladder_{name}.png"
    shutil.copyfile(rec["figure"], figure)
    costs = [_core_hours(c) for c in cases]
    return {"name": name,
            "command": "python benchmarks/erosion_study.py --ladder "
                       + " ".join(map(str, cases)) + f" --name {name}",
            "points": [{k: v for k, v in p.items() if k != "v_batches"} for p in rec["points"]],
            "fit": rec["fit"], "proportional": rec["proportional"],
            "determined": rec["determined"], "why_not": rec["why_not"],
            "lines": rec["lines"], "span": rec["span"],
            "figure": str(figure.relative_to(ROOT)),
            "wall_s_windows": sum(c[0] for c in costs),
            "core_hours": sum(c[1] for c in costs)}


def ladder_table(rec: dict) -> str:
    """A ladder record's points as a markdown table (docs/results.md takes it as printed)."""
    from coupler.report.ladder import SPAN_FROM

    def when(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    header = ("| run | U0 [m/s] | intact plate's tau [Pa] | first bond [s] | "
              "first detachment [s] | eroding plate's tau [Pa] | v_er [1e-4 m/s] | "
              "v_er / tau [1e-4 m^2 s/kg] | eroding span [s] |")
    rows = [header, "|---|---|---|---|---|---|---|---|---|"]
    for p in rec["points"]:
        if "skipped" in p:
            rows.append(f"| {p['run']} | {p['velocity_m_s']:g} | | | | | | | {p['skipped']} |")
            continue
        rate = (f"{p['rate_per_stress'] * 1e4:.2f} +- {p['rate_per_stress_se'] * 1e4:.2f}"
                if p["eroding"] else "-")
        v = (f"{p['v'] * 1e4:.2f} +- {p['v_se'] * 1e4:.2f}" if p["eroding"]
             else f"0 (under {100 * SPAN_FROM:g} % eroded in {p['t_solid_last_s']:.1f} s)")
        span = f"{p['span_s'][0]:.1f}-{p['span_s'][1]:.1f}" if p["eroding"] else "-"
        tau = f"{p['tau']:.3f} +- {p['tau_se']:.3f}" if p["eroding"] else "-"
        intact = (f"{p['tau_intact']:.3f} +- {p['tau_intact_se']:.3f}" if "tau_intact" in p
                  else "-")
        rows.append(f"| {p['run']} | {p['velocity_m_s']:g} | {intact} "
                    f"| {when(p['first_broken_bond_s'])} "
                    f"| {when(p['first_detachment_s'])} | {tau} "
                    f"| {v} | {rate} | {span} |")
    return "\n".join(rows)


def write_laws(new: list[dict], path: Path = LAW, ladders: list[dict] | None = None) -> dict:
    """``path`` with the records of ``new`` (and the ladder records of ``ladders``) in place of
    any of the same name (others kept)."""
    previous = json.loads(path.read_text()) if path.exists() else {}
    old = previous.get("records", [])
    names = {r["name"] for r in new}
    records = [r for r in old if r.get("name") not in names] + new
    ladders = ladders or []
    names = {r["name"] for r in ladders}
    ladders = [r for r in previous.get("ladders", []) if r["name"] not in names] + ladders
    out = {"what": "erosion laws v_er = k_d (tau - tau_c) (thesis 5.11): one record per coupled "
                   "run, per region, as erosim report fitted them; ladders: one material's "
                   "law from runs at several flow speeds, as erosim law RUN RUN ... fits it",
           "units": "tau_c: Pa, k_d: m^2 s/kg", "thesis": THESIS_LAW,
           "determined": any(r["determined"] for r in records + ladders),
           "records": records, "ladders": ladders}
    path.write_text(json.dumps(out, indent=2) + "\n")
    return out


def family(r: dict) -> str:
    """The kind of case a record is, for the figure's series (what is held apart from the
    resolution): lattice, start, forcing layers, material and damping."""
    c = r["case"]
    lattice = ("the thesis's 12 + 2 layers" if c["solid_layers"] == "12 + 2"
               else "the fluid's lattice")
    parts = [lattice, "ramped" if c["start"].startswith("loads ramped") else "sudden"]
    if c["forcing_layers"] != 1:
        parts.append(f"{c['forcing_layers']} forcing layers")
    if c["youngs_modulus_Pa"] != 50.0:
        parts.append(f"E = {c['youngs_modulus_Pa']:g} Pa")
    if c["youngs_modulus_Pa"] != 50.0 or c["fracture_energy_J_m2"] != 1.32e-3:
        parts.append(f"G0 = {c['fracture_energy_J_m2']:.3g}")
    if c.get("velocity_m_s", 0.5) != 0.5:  # records before the ladder ran at 0.5 m/s
        parts.append(f"U0 = {c['velocity_m_s']:g} m/s")
    if c.get("damping_number") is not None:
        parts.append(f"Phic = {c['damping_number']:g}")
    elif c["damping"] != 1000.0:
        parts.append(f"c = {c['damping']:g}")
    return ", ".join(parts)


def plot(records: list[dict], path: Path) -> None:
    """Milestones and the intact stress ratio against the fluid's cells per height."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 6.2), width_ratios=(3, 2))
    groups: dict[str, list[dict]] = {}
    for r in records:
        groups.setdefault(family(r), []).append(r)
    markers = {"first_broken_bond_s": "o", "first_detachment_s": "s"}
    for k, (name, rs) in enumerate(sorted(groups.items())):
        colour = plt.cm.tab20(k % 20)  # more series than the ten default colours
        count = Counter(r["case"]["cells_per_height"] for r in rs)
        placed: Counter = Counter()
        for r in rs:  # the same resolution's runs side by side, half a cell apart
            cells = r["case"]["cells_per_height"]
            x = cells + 0.5 * (placed[cells] - (count[cells] - 1) / 2)
            placed[cells] += 1
            for key, m in markers.items():
                if r[key] is not None:
                    ax.plot(x, r[key], m, color=colour, mfc=colour if m == "o" else "none",
                            label=name if (r is rs[0] and m == "o") else None)
            sr = r["stress_ratio"].get("coupled_before_first_broken_bond")
            if sr:
                bx.errorbar(x, sr["ratio"], yerr=sr["standard_error"], fmt="o", color=colour,
                            capsize=3)
    for key, m in markers.items():
        ax.plot(THESIS["cells_per_height"], THESIS[key], m, color="k", ms=11, mfc="none",
                mew=2)
        ax.axhline(THESIS[key], color="k", lw=0.6, ls=":")
    ax.plot([], [], "ko", ms=9, mfc="none", mew=2, label="thesis (Table 4.1 scene)")
    ax.plot([], [], "ko", mfc="k", label="first broken bond (filled)")
    ax.plot([], [], "ks", mfc="none", label="first detachment (open)")
    ax.set_yscale("log")
    ax.set_xlabel("fluid cells per channel height")
    ax.set_ylabel("time since the solid started [s]")
    ax.set_title("erosion onset against resolution (L0 = 0.1 m, U0 = 0.5 m/s unless named)",
                 fontsize=10)
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=7,
               frameon=False)  # below the panels: no series hidden under it
    bx.axhline(THESIS["stress_ratio_before_rupture"], color="k", ls=":",
               label=f"thesis, elastic / rigid: {thesis.STRESS_RATIO_BEFORE_RUPTURE}")
    bx.axhline(1.0, color="0.6", lw=0.6)
    bx.set_xlabel("fluid cells per channel height")
    bx.set_ylabel("plate drag / rigid top wall's stress, intact")
    bx.set_title("intact stress ratio +- standard error (a lower bound)", fontsize=9)
    bx.legend(fontsize=7)
    for a in (ax, bx):
        a.set_xticks(sorted({r["case"]["cells_per_height"] for r in records} | {96}))
    fig.tight_layout(rect=(0, 0.2, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", type=Path, help="bench_nonmatching work folders "
                        "or coupled case folders (none: redraw the figure from --output)")
    parser.add_argument("--output", type=Path, default=OUT)
    parser.add_argument("--figure", type=Path, default=None,
                        help="figure path (default: the output's name with .png)")
    parser.add_argument("--law", type=Path, nargs="+", default=None, metavar="CASE",
                        help="write the erosion laws of these coupled cases instead")
    parser.add_argument("--report", type=Path, default=None,
                        help="with --law and one CASE: the run's report.json (default "
                             "CASE/report/)")
    parser.add_argument("--ladder", type=Path, nargs="+", default=None, metavar="CASE",
                        help="write the ladder law of these runs of one material at several "
                             "flow speeds instead (one run: its point alone)")
    parser.add_argument("--name", default="ladder", help="with --ladder: the record's name")
    args = parser.parse_args()
    if args.ladder is not None:
        try:  # one run: its rung alone (its point, no line), e.g. a rung on another grid
            rec = ladder(args.ladder, args.name)
        except ValueError as error:
            raise SystemExit(str(error)) from None
        for line in rec["lines"]:
            print(line)
        print(ladder_table(rec))
        out = write_laws([], ladders=[rec])
        print(f"wrote {LAW} ({len(out['ladders'])} ladder records)")
        return 0
    if args.law is not None:
        if args.report is not None and len(args.law) > 1:
            raise SystemExit("--report names one run's report: give one CASE with it")
        new = []
        for case in args.law:
            report = args.report or case / "report" / "report.json"
            if not report.exists():
                raise SystemExit(f"{report}: no report; run erosim report {case} first")
            new.append(law(case, report))
            for r in new[-1]["regions"]:
                print(f"{case.name}, {r['region']}: determined {r['determined']}; "
                      f"{r.get('why_not') or ''}")
        out = write_laws(new)
        print(f"wrote {LAW} ({len(out['records'])} records)")
        return 0
    old = json.loads(args.output.read_text()).get("records", []) if args.output.exists() else []
    figure = args.figure or args.output.with_suffix(".png")
    if not args.runs:
        if not old:
            raise SystemExit(f"{args.output}: no records to draw; name RUN folders")
        plot(old, figure)
        print(f"wrote {figure} ({len(old)} records)")
        return 0
    new = [dict(record(c), command=f"python benchmarks/erosion_study.py {c}")
           for c in cases(args.runs)]
    names = {r["name"] for r in new}
    records = [r for r in old if r["name"] not in names] + new
    out = {"what": "erosion-onset study: milestones in seconds since the solid started",
           "command": "python benchmarks/erosion_study.py RUN ...: adds (or replaces) the "
                      "records of the RUNs, the others kept; a record names its own command "
                      "since the flow-speed ladder's",
           "last_command": "python benchmarks/erosion_study.py " + " ".join(map(str, args.runs)),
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
    plot(records, figure)
    print(f"wrote {args.output} ({len(records)} records) and {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
