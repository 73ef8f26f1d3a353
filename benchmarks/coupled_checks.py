"""The coupled runs' checks of docs/results.md, measured: the figures the tests of the coupled
laminar scene (``workflows/scenes/coupled_laminar_shear.toml``) assert on.

Each check runs the cases of its test (tests/coupling/test_coupled.py,
test_coupled_nonmatching.py) with the same functions, those of
:mod:`coupler.coupling.laminar_cases` (the scenes derived from the shipped one, the runs, the
figures read from their records): the plate's static top displacement against tau_w h_p / G
with the continuum and the lattice calibration, the solid's total load against the fluid's
total force on the plate every window, two similar scenes' non-dimensional histories, a run
restarted from its checkpoint against the uninterrupted run (the matching plate, dynamic and
quasi-static, and a lattice finer than the fluid's cells), and the wall time of ``erosim run``
of the shipped scene split into fluid, solid, exchange and coupler (the command itself, whose
run also gives the static deflection and the load balance, as the tests' ``steady`` run
does). The figures go to benchmarks/results/coupled_checks.json, each with what it is, its
requirement where its test has one, and its wall time; docs/results.md's coupled-checks block
is rendered from it (benchmarks/results_blocks/coupled_checks.py). Not measured here, read by
their own blocks from their records: the coupler killed at random moments
(kill_restart.json: ``python benchmarks/bench_kill_restart.py``) and the malformed frames
(fuzz_exchange.json: ``python benchmarks/fuzz_exchange.py``).

Usage (OpenFOAM's environment loaded: ``. workflows/env.sh``)::

    python benchmarks/coupled_checks.py    # every check, one line each; writes the record
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
from check_records import machine, measure_each, write_record

from coupler.coupling import CoupledRun
from coupler.coupling.history import TIMING
from coupler.coupling.laminar_cases import (
    RESTART_COMPARED,
    finer_plate_scene,
    history_rows,
    nondimensional_history,
    restarted_histories,
    similar_scene,
    solid_checkpoint_state,
    static_deflection,
    window_loads,
)
from coupler.coupling.plate import plate_from_scene
from coupler.foam.case import write_case
from coupler.scene import scene_from_dict
from peridynamics.elastic_constants import lattice_shear_modulus

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "workflows" / "scenes" / "coupled_laminar_shear.toml"
OUT = Path(__file__).resolve().parent / "results" / "coupled_checks.json"
COMMAND = "python benchmarks/coupled_checks.py"
RUN_COMMAND = "erosim run workflows/scenes/coupled_laminar_shear.toml -o DIR"
#: test_laminar_plate_reaches_static_shear_deflection's "static": the top displacement's
#: relative change over the last 20 windows
DRIFT_REQUIREMENT = 1e-3
SIMILAR_FACTOR = 3.0  # test_similar_scenes_give_the_same_nondimensional_history's U0 x 3


def shipped_raw(**sections: dict) -> dict:
    """The shipped scene as its TOML dict, each section of ``sections`` merged over it (as
    tests/conftest.py's ``shipped_raw``)."""
    raw = tomllib.loads(SCENE.read_text())
    for section, values in sections.items():
        raw.setdefault(section, {}).update(values)
    return raw


def shipped_run(work: Path) -> Path:
    """The shipped scene run to its end by ``erosim run`` in ``work/shipped`` (once)."""
    case = work / "shipped"
    if not (case / "history.h5").exists():
        erosim = Path(sys.executable).parent / "erosim"
        subprocess.run([str(erosim), "run", str(SCENE), "-o", str(case)], check=True,
                       stdout=subprocess.DEVNULL)
    return case


def wall_time_split(work: Path) -> dict:
    """``erosim run`` of the shipped scene: the command's wall time and its windows' wall time
    per part (``windows/timing`` summed, the line the command prints)."""
    start = time.perf_counter()
    case = shipped_run(work)
    command_s = time.perf_counter() - start
    rows = history_rows(case, ("windows/timing", "windows/steps", "windows/time"))
    parts = rows["windows/timing"].sum(axis=0)
    return {"what": "wall time of `erosim run` of the shipped scene (fluid on 1 rank), and its "
                    "windows' wall time per part summed: the fluid's step and wait, the solid's "
                    "window, the exchange of frames, the coupler's own work (history, checks)",
            "command": RUN_COMMAND, "windows": len(rows["windows/steps"]),
            "steps_per_window": sorted(set(rows["windows/steps"].tolist())),
            "end_time_t0": float(rows["windows/time"][-1]), "command_s": command_s,
            **{f"{part}_s": float(parts[getattr(TIMING, part)]) for part in TIMING._fields}}


def _deflection(case: Path, raw: dict, requirement: float | None) -> dict:
    """One run's static deflection against tau_w h_p / G and the lattice's C44 / G."""
    u_top, expected, u_before = static_deflection(case, raw)
    scene = scene_from_dict(raw)
    material = plate_from_scene(scene).material
    off, drift = u_top / expected - 1.0, abs(u_before / u_top - 1.0)
    return {"calibration": raw["solid"]["calibration"],
            "marker_layers": scene["coupling"]["marker_layers"], "u_top_m": u_top,
            "tau_h_over_g_m": expected, "relative_off": off,
            "change_over_last_20_windows": drift,
            "c44_over_g": lattice_shear_modulus(material) / material.shear_modulus,
            "requirement": requirement,
            "met": None if requirement is None else bool(abs(off) <= requirement
                                                         and drift <= DRIFT_REQUIREMENT)}


def static_top_displacement(work: Path) -> dict:
    """test_laminar_plate_reaches_static_shear_deflection (the shipped run, continuum
    calibration, surface markers), and the same scene with the lattice calibration (no test:
    the test's comment), with surface markers and with every particle a marker."""
    runs = [_deflection(shipped_run(work), shipped_raw(), 0.05)]
    for layers in (1, 0):
        lattice = shipped_raw(solid={"calibration": "lattice"},
                              coupling={"marker_layers": layers})
        case = work / f"lattice_{layers}"
        write_case(scene_from_dict(lattice), case)
        CoupledRun(case, stream=None).run()
        runs.append(_deflection(case, lattice, None))
    return {"what": "the plate's mean top displacement in the last window against tau_w h_p / G "
                    "(tau_w the window-mean force on the plate over its area, G = E / 2.5), m = 2: "
                    "the continuum calibration with surface markers (marker_layers = 1; the "
                    "shipped scene; the test's requirement: within 5 %, unchanged to 1e-3 over "
                    "the last 20 windows), the lattice calibration with surface markers and with "
                    "every particle a marker (marker_layers = 0); the lattice's own C44 / G",
            "drift_requirement": DRIFT_REQUIREMENT, "runs": runs}


def load_balance(work: Path) -> dict:
    """test_solid_receives_minus_what_the_fluid_receives on the shipped run."""
    fluid_on_plate, solid = window_loads(shipped_run(work))
    scale = float(np.abs(fluid_on_plate).max())
    tol = 1e-12
    return {"what": "every window: the total load the solid received (sum b_i V_i) against the "
                    "fluid's total force on the plate, x and y, over the largest force; the "
                    "solid's net normal load (the plate-mean normal load removed) over it",
            "windows": len(solid), "largest_force_n": scale,
            "tangential_off_over_largest": float(np.abs(solid[:, :2] - fluid_on_plate[:, :2]).max()
                                                 / scale),
            "normal_over_largest": float(np.abs(solid[:, 2]).max() / scale),
            "requirement": tol,
            "met": bool(np.allclose(solid[:, :2], fluid_on_plate[:, :2], rtol=tol,
                                    atol=tol * scale)
                        and np.allclose(solid[:, 2], 0.0, atol=tol * scale))}


def similar_histories(work: Path) -> dict:
    """test_similar_scenes_give_the_same_nondimensional_history: the scene to t = 2 and the
    similar one at U0 x 3."""
    a = shipped_raw(time={"end_time": 2.0})
    histories = []
    for name, raw in (("a", a), ("b", similar_scene(a, SIMILAR_FACTOR))):
        case = work / f"similar_{name}"
        write_case(scene_from_dict(raw), case)
        CoupledRun(case, stream=None).run()
        histories.append(nondimensional_history(case))
    ha, hb = histories
    off = {name: float(np.abs(ha[name] - hb[name]).max() / np.abs(ha[name]).max())
           for name in ("force", "displacement")}
    time_off = float(np.abs(hb["time"] / ha["time"] - 1.0).max())
    requirement = {"force": 1e-9, "displacement": 1e-9, "time": 1e-12}
    met = (np.allclose(ha["force"], hb["force"], rtol=1e-9,
                       atol=1e-9 * np.abs(ha["force"]).max())
           and off["displacement"] < requirement["displacement"]
           and np.allclose(ha["time"], hb["time"], rtol=requirement["time"]))
    return {"what": "two similar scenes (U0 x 3, E and G0 x 9, both dampings x 3) to t = 2: the "
                    "largest difference of their non-dimensional forces and surface "
                    "displacements over the largest, and of their window times, relative",
            "factor": SIMILAR_FACTOR, "windows": len(ha["time"]),
            "force_off_over_largest": off["force"],
            "displacement_off_over_largest": off["displacement"],
            "time_relative_off": time_off, "requirement": requirement, "met": bool(met)}


def _restart_case(work: Path, name: str, raw: dict, solid_state: bool) -> dict:
    """One restart check: 20 windows straight; stopped after 13, restarted from window 10 (in
    a folder of ``work`` named after ``name``: OpenFOAM refuses spaces and commas)."""
    folder = work / ("restart_" + "".join(ch if ch.isalnum() else "_" for ch in name))
    straight, resumed, checkpoint, h1, h2 = restarted_histories(raw, folder)
    result = {"case": name, "checkpoint": checkpoint,
              "windows": h2["windows/index"].tolist() == list(range(20)),
              "moved_after_checkpoint": bool(np.abs(h1["surface_displacement"][10:]).max() > 0)}
    for dataset in RESTART_COMPARED[1:]:
        result[dataset] = {"bit_for_bit": bool(np.array_equal(h1[dataset], h2[dataset])),
                           "largest_difference": float(np.abs(h1[dataset] - h2[dataset]).max())}
    if solid_state:
        s1, s2 = (solid_checkpoint_state(case, checkpoint) for case in (straight, resumed))
        result["solid_state_bit_for_bit"] = bool(
            set(s1) == set(s2) and all(np.array_equal(s1[k], s2[k]) for k in s1))
    return result


def restart(work: Path) -> dict:
    """test_restart_matches_an_uninterrupted_run (dynamic and quasi-static) and
    test_a_restarted_nonmatching_run_equals_the_uninterrupted_run (2.4 layers per cell)."""
    settings = {"time": {"end_time": 3.0}, "coupling": {"checkpoint_every": 5}}
    quasi_static = shipped_raw(**settings)
    quasi_static["solid"]["dynamics"] = "quasi-static"
    finer = finer_plate_scene(shipped_raw(), 24)
    for section, values in settings.items():
        finer[section].update(values)
    cases = [_restart_case(work, "matching plate (dynamic)", shipped_raw(**settings), False),
             _restart_case(work, "matching plate (quasi-static)", quasi_static, False),
             _restart_case(work, "2.4 solid layers per fluid cell", finer, True)]
    return {"what": "a run of 20 windows (checkpoints every 5) against the same run stopped "
                    "after window 13 and restarted from its checkpoint of window 10: the "
                    "surface displacements and forces of every window, and (the finer lattice) "
                    "the solid's checkpoint state both runs start window 10 from",
            "requirement": "equal to the last bit", "cases": cases}


def _restart_line(r: dict) -> str:
    same = all(c[d]["bit_for_bit"] for c in r["cases"] for d in RESTART_COMPARED[1:])
    return f"{len(r['cases'])} cases {'bit-for-bit' if same else 'DIFFER'}"


#: the checks in the table's order: name -> (function, its one printed line from its result)
CHECKS: dict[str, tuple[Callable[[Path], dict], Callable[[dict], str]]] = {
    "wall_time_split": (wall_time_split, lambda r: ", ".join(
        f"{part} {r[part + '_s']:.1f} s" for part in TIMING._fields)
        + f" ({r['windows']} windows, command {r['command_s']:.1f} s)"),
    "static_top_displacement": (static_top_displacement, lambda r: "; ".join(
        f"{p['calibration']} (marker layers {p['marker_layers']}) {p['relative_off']:+.2%}"
        for p in r["runs"])),
    "load_balance": (load_balance, lambda r: (
        f"tangential {r['tangential_off_over_largest']:.1e}, normal "
        f"{r['normal_over_largest']:.1e} of the largest force")),
    "similar_histories": (similar_histories, lambda r: (
        f"force {r['force_off_over_largest']:.1e}, displacement "
        f"{r['displacement_off_over_largest']:.1e}, time {r['time_relative_off']:.1e}")),
    "restart": (restart, _restart_line),
}


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="coupled_checks_") as tmp:
        work = Path(tmp)
        checks = measure_each({name: (partial(measure, work), line)
                               for name, (measure, line) in CHECKS.items()})
    write_record(OUT, {"what": "the coupled laminar scene's checks of the tests "
                               "(tests/coupling/), measured", "scene": SCENE.name,
                       "command": COMMAND, "machine": machine(), "checks": checks})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
