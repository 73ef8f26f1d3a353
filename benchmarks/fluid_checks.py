"""The laminar checks of the fluid and of the immersed boundary in docs/results.md, measured:
the figures their tests assert on, from the same cases and the same measuring code.

Each check runs the case of its test with the package functions the test calls:

- the laminar channel at Re 20, serial and on 2 MPI ranks (tests/foam/test_channel_laminar.py;
  :mod:`coupler.foam.poiseuille`);
- the rigid 4-layer plate at Re 20, at rest and translating (tests/openfoam_case/
  test_ibm_plate.py; :mod:`coupler.immersed_wall.laminar_plate`), and the same plate with the
  one-sweep ``predictor = "jacobi"`` (not a test: what that predictor costs in accuracy);
- the 6-layer plate whose budget is checked, forced at its top layer and at every layer
  (tests/immersed_wall/test_ibm_budget.py; :mod:`coupler.immersed_wall.budget_plate`,
  :mod:`coupler.immersed_wall.budget`).

Each figure goes to benchmarks/results/fluid_checks.json with what it is and, where the test
asserts on it, the test's requirement and whether it is met; each check with its wall time.
The exit status is 1 when a requirement is missed. Not measured here, read by the blocks from
their own records: the turbulent channel (channel_re4500.json, ``make bench-channel``), the
exchange round trip and the option's cost (ibm.json, ``python benchmarks/bench_ibm.py
--parts exchange,cost``), the interface offsets (interface_laminar.json, ``python
benchmarks/bench_interface.py``).

Usage::

    . workflows/env.sh && python benchmarks/fluid_checks.py    # every check; writes the record
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

from check_records import machine, measure_each, write_record

from coupler.foam.case import write_case
from coupler.foam.poiseuille import poiseuille_errors, run_difference
from coupler.foam.run import run_case
from coupler.immersed_wall.budget import momentum_balance
from coupler.immersed_wall.budget_plate import (
    RE,
    interior_from_top,
    layer_force_shares,
    run_forcing,
)
from coupler.immersed_wall.laminar_plate import (
    couette_poiseuille,
    plate_momentum_balance,
    plate_scene,
    poiseuille_over_plate,
)
from coupler.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "fluid_checks.json"
COMMAND = "python benchmarks/fluid_checks.py"
LAMINAR_CHANNEL = ROOT / "workflows" / "scenes" / "laminar_channel.toml"
U_PLATE = 0.5  # test_translating_plate_gives_couette_poiseuille's plate velocity


def figure(what: str, value, requirement: tuple[str, bool] | None = None) -> dict:
    """One measured figure: what it is, its value and, where a test asserts on it, the
    requirement (as the test states it) and whether the value meets it."""
    out = {"what": what, "value": value}
    if requirement is not None:
        out["requirement"], out["met"] = requirement[0], bool(requirement[1])
    return out


def _run(scene, case: Path, nranks: int = 1) -> Path:
    write_case(scene, case, nranks=nranks)
    run_case(case, nranks=nranks, stream=None)
    return case


def laminar_channel(work: Path, cases: dict) -> dict:
    """test_laminar_channel_reaches_poiseuille_parabola and ..._pressure_gradient_is_12_over_re:
    the shipped laminar channel (32 cells across, Re 20) run serially to t = 25."""
    scene = load_scene(LAMINAR_CHANNEL)
    cases["channel"] = _run(scene, work / "laminar_serial")
    r = poiseuille_errors(scene, cases["channel"])
    return {"what": "laminar channel, Re 20, 32 cells across, serial, t = 25",
            "profile_error": figure("max |u - 6 z (1 - z)| / u_c", r["profile_error"],
                                    ("< 5e-3", r["profile_error"] < 5e-3)),
            "cross_stream": figure("largest |v|, |w| (U_b)", r["cross_stream"],
                                   ("< 1e-6", r["cross_stream"] < 1e-6)),
            "gradient_relative_off": figure(
                "driving pressure gradient / (12 / Re) - 1", r["gradient_relative_off"],
                ("within 1e-2", abs(r["gradient_relative_off"]) <= 1e-2))}


def laminar_channel_mpi(work: Path, cases: dict) -> dict:
    """test_two_rank_mpi_run_matches_serial: the same channel on 2 ranks, reconstructed,
    against the serial run."""
    scene = load_scene(LAMINAR_CHANNEL)
    r = run_difference(scene, _run(scene, work / "laminar_mpi", nranks=2), cases["channel"])
    return {"what": "laminar channel on 2 MPI ranks against the serial run, t = 25",
            "velocity_off_over_u_c": figure(
                "max |u_mpi - u_serial| / u_c", r["velocity_off_over_u_c"],
                ("< 1e-5", r["velocity_off_over_u_c"] < 1e-5)),
            "gradient_relative_off": figure(
                "|G_mpi / G_serial - 1|", r["gradient_relative_off"],
                ("within 1e-5", r["gradient_relative_off"] <= 1e-5))}


def ibm_plate(work: Path, cases: dict) -> dict:
    """test_ibm_plate_poiseuille_profile_above_effective_wall and test_ibm_plate_momentum_
    balance: the rigid 4-layer plate at rest, 16 multidirect iterations, t = 30."""
    scene = plate_scene()
    case = _run(scene, work / "ibm_rigid")
    r, b = poiseuille_over_plate(scene, case), plate_momentum_balance(scene, case)
    cases["plate"] = r
    return {"what": ("laminar Poiseuille flow at Re 20 over a rigid 4-layer IBM plate (8 x 4 x "
                     "36 cells), 16 multidirect iterations, t = 30"),
            "profile_error": figure(
                "profile above the plate vs the parabola on the fitted effective wall: max "
                "error / u_c", r["profile_error"], ("< 2e-2", r["profile_error"] < 0.02)),
            "wall_shift_dx": figure(
                "effective wall - top marker layer (dx; negative: below it)",
                r["wall_shift_dx"], ("|shift| < 0.5", abs(r["wall_shift_dx"]) < 0.5)),
            "residual": figure("no-slip residual at the markers after the iterations / U_b",
                               r["residual"], ("< 1e-3", r["residual"] < 1e-3)),
            "imbalance": figure(
                "(F_plate + wall shear - G V_fluid) / (G V_fluid)", b["imbalance"],
                ("|imbalance| < 5e-3", abs(b["imbalance"]) < 5e-3)),
            "force_x": figure("force on the plate (predictor \"solve\")", r["force_x"],
                              ("> 0", r["force_x"] > 0))}


def ibm_plate_translating(work: Path, cases: dict) -> dict:
    """test_translating_plate_gives_couette_poiseuille: the plate moving at u_p = 0.5 against
    Couette-Poiseuille flow on the resting plate's effective wall."""
    scene = plate_scene(velocity=[U_PLATE, 0.0, 0.0])
    r = couette_poiseuille(scene, _run(scene, work / "ibm_translating"), cases["plate"]["z_w"],
                           U_PLATE)
    off = max(abs(v / U_PLATE - 1.0) for v in r["marker_velocity"])
    return {"what": "the same plate translating at u_p = 0.5",
            "profile_error": figure("Couette-Poiseuille: max error / the peak velocity",
                                    r["profile_error"], ("< 2e-2", r["profile_error"] < 0.02)),
            "marker_velocity_off": figure(
                "largest |u at a marker layer / u_p - 1| (Roma kernel interpolation)", off,
                ("within 1e-2", off <= 1e-2)),
            "residual": figure("no-slip residual / U_b", r["residual"])}


def ibm_plate_jacobi(work: Path, cases: dict) -> dict:
    """Not a test: the rigid plate of :func:`ibm_plate` with ``[plate] predictor = "jacobi"``,
    its force against the exact predictor's."""
    scene = plate_scene(predictor="jacobi")
    r = poiseuille_over_plate(scene, _run(scene, work / "ibm_jacobi"))
    solve = cases["plate"]["force_x"]
    return {"what": "the rigid plate with predictor = \"jacobi\" (one sweep for u*)",
            "force_x": figure("force on the plate", r["force_x"]),
            "force_x_solve": figure("force on the plate with \"solve\" (ibm_plate)", solve),
            "force_off": figure("force with \"jacobi\" / with \"solve\" - 1",
                                r["force_x"] / solve - 1.0),
            "residual": figure("no-slip residual / U_b", r["residual"])}


def _budget(work: Path, name: str, layers: int | None) -> tuple[dict, object]:
    case = work / f"ibm_{name}"
    run_forcing(case, layers)
    b = momentum_balance(case)
    u = interior_from_top(case)
    shares = [float(x) for x in layer_force_shares(case)]
    return {"imbalance": figure("G V_fluid = F_plate + (tau_top + tau_bottom) A, with "
                                "OpenFOAM's wallShearStress: imbalance / G V_fluid",
                                b.imbalance, ("|imbalance| < 5e-3", abs(b.imbalance) < 5e-3)),
            "interior_u_from_top": figure(
                "plane-mean u of the plate's cell layers, the top marker layer's first [U_b]",
                [float(x) for x in u]),
            "marker_layer_force_shares": figure(
                "force on each marker layer / F_plate, the top layer first", shares),
            "lower_over_analytic": figure("(F_plate + tau_bottom A) / A over 6 nu U_b / H",
                                          b.lower_stress / (6.0 / RE))}, (b, u)


def budget_top_layer(work: Path, cases: dict) -> dict:
    """The budget plate forced at its top marker layer only (test_ibm_budget.py's
    ``top_layer``: test_a_plate_forced_at_its_top_layer_leaks_momentum_to_the_bottom_wall)."""
    out, (b, u) = _budget(work, "top_layer", 1)
    cases["top_layer"] = b
    deep = float(abs(u[3:]).max())
    return {"what": ("6-layer rigid plate, 32 cells per height, Re 20, interface offset 0, "
                     "t = 20: the top marker layer forcing alone"), **out,
            "bottom_share": figure("bottom wall's share of the plate's stress, tau_bottom A / "
                                   "(F_plate + tau_bottom A)", b.bottom_share,
                                   ("5e-3 < share < 2e-2", 5e-3 < b.bottom_share < 2e-2)),
            "interior_below_3": figure("largest |plane-mean u| 3 or more cells below the top "
                                       "marker layer [U_b]", deep,
                                       ("> 1e-3 (its interior flows)", deep > 1e-3))}


def budget_every_layer(work: Path, cases: dict) -> dict:
    """The budget plate forced at every layer (``every_layer``:
    test_a_plate_forced_at_every_layer_holds_its_interior)."""
    out, (b, u) = _budget(work, "every_layer", None)
    alone = cases["top_layer"].bottom_share
    deep = float(abs(u[3:]).max())
    return {"what": "the same plate forcing every layer", **out,
            "bottom_share": figure(
                "bottom wall's share of the plate's stress", b.bottom_share,
                ("|share| < |top layer's share| / 4", abs(b.bottom_share) < abs(alone) / 4)),
            "interior_below_3": figure("largest |plane-mean u| 3 or more cells below the top "
                                       "marker layer [U_b]", deep, ("< 1e-3", deep < 1e-3)),
            "interior_below_2": figure("|plane-mean u| 2 cells below the top marker layer",
                                       float(abs(u[2])), ("< 3e-3", abs(u[2]) < 3e-3))}


#: check name -> measure (work folder, the cases and results later checks need)
CHECKS: dict[str, Callable[[Path, dict], dict]] = {
    "laminar_channel": laminar_channel, "laminar_channel_mpi": laminar_channel_mpi,
    "ibm_plate": ibm_plate, "ibm_plate_translating": ibm_plate_translating,
    "ibm_plate_jacobi": ibm_plate_jacobi, "budget_top_layer": budget_top_layer,
    "budget_every_layer": budget_every_layer,
}


def _line(result: dict) -> str:
    parts = []
    for key, f in result.items():
        if isinstance(f, dict) and "value" in f:
            v = f["value"]
            text = (", ".join(f"{x:+.3g}" for x in v) if isinstance(v, list) else f"{v:.3g}")
            parts.append(f"{key} {text}" + ("" if f.get("met", True) else " (MISSED)"))
    return "; ".join(parts)


def main() -> int:
    cases: dict = {}
    with tempfile.TemporaryDirectory(prefix="erosim_fluid_checks_") as tmp:
        work = Path(tmp)
        checks = measure_each({name: (partial(measure, work, cases), _line)
                               for name, measure in CHECKS.items()})
    missed = [f"{name}.{key}" for name, r in checks.items() for key, f in r.items()
              if isinstance(f, dict) and f.get("met") is False]
    write_record(OUT, {"what": ("the laminar fluid and immersed-boundary checks of the tests "
                                "(tests/foam/test_channel_laminar.py, tests/openfoam_case/"
                                "test_ibm_plate.py, tests/immersed_wall/test_ibm_budget.py), "
                                "measured"),
                       "command": COMMAND, "date": time.strftime("%Y-%m-%d %H:%M"),
                       "machine": machine(), "missed": missed, "checks": checks})
    if missed:
        print(f"requirements missed: {', '.join(missed)}")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
