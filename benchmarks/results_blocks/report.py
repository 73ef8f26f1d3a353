"""The reduced scene's block of docs/results.md ("Turbulent erosion, the reduced scene"): the
run's key numbers from its ``erosim report`` record (``report_erosion_reduced/report.json``) and
its windows' wall time from ``erosion_law.json``, against the thesis's values
(:mod:`coupler.thesis`)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from coupler import thesis
from results_blocks.common import named

RECORDS = Path(__file__).resolve().parents[1] / "results"
#: the erosion law's record of the same run, in benchmarks/results/
LAW = "erosion_law.json"


def _count(n: int) -> str:
    """An integer with a space between thousands: 548 029."""
    return f"{n:,}".replace(",", " ")


def _pm(value: float, error: float, digits: int = 1) -> str:
    """A value and its standard error on one power of ten: -(4.1 +- 1.0)e-4."""
    exponent = int(f"{abs(value):.1e}".split("e")[1])
    scale = 10.0 ** exponent
    sign = "-" if value < 0 else ""
    return f"{sign}({abs(value) / scale:.{digits}f} +- {error / scale:.{digits}f})e{exponent}"


def _region(text: str) -> str:
    """'0.7 <= x <= 1.01, 0.271 <= y <= 0.479 L0' as '0.7-1.01 x 0.271-0.479 L0'."""
    x, y = (part.strip().removesuffix(" L0").split(" <= ") for part in text.split(","))
    return f"{x[0]}-{x[2]} x {y[0]}-{y[2]} L0"


def _rows(report: dict, law: dict) -> list[tuple[str, str, str]]:
    run, damage, early = report["run"], report["damage"], report["damage"]["early_bonds"]
    loads, erosion = report["loads"], report["erosion"]
    region = erosion["regions"][0]
    fit = region["fit"]
    eroded, end = thesis.ERODED_BY_END
    law_text = (f"k_d = {_pm(fit['k_d'], fit['k_d_se'])} m^2 s/kg" if not fit["determined"]
                else f"tau_c = {fit['tau_c']:.2f} +- {fit['tau_c_se']:.2f} Pa, k_d = "
                     f"{_pm(fit['k_d'], fit['k_d_se'])} m^2 s/kg")
    return [
        ("first broken bond after the solid started",
         (f"{run['first_broken_bond_t_solid_s']:.2f} s, "
          f"{early['most_broken_xz_angle_deg']:.0f} degrees in x-z "
          f"({early['most_broken_over_mean_direction']:.1f} times the mean direction's count): "
          "shear fracture"),
         f"~{thesis.FIRST_BROKEN_BOND_S} s, {thesis.FIRST_BONDS_DIRECTION}"),
        ("shear strength tau* = E s0 / 3; from the broken bonds' median stretch",
         (f"{damage['shear_strength_Pa']:.3f} Pa; "
          f"{early['shear_strength_from_median_stretch_Pa']:.3f} Pa"),
         f"{thesis.SHEAR_STRENGTH_PA} Pa"),
        ("first detached particle", f"{run['first_detachment_t_solid_s']:.2f} s",
         f"{thesis.FIRST_DETACHMENT_S} s"),
        ("where the plate erodes",
         (f"at its surface, in one patch (up to {1e3 * erosion['max_depth_m']:.1f} mm of "
          f"{1e3 * erosion['plate_height_m']:.1f} mm deep)"),
         thesis.WHERE_IT_ERODES),
        ("end",
         (f"{run['t_solid_last_s']:.2f} s: the plate comes apart "
          f"({_count(run['eroded_particles'])} eroded, {_count(run['bonds_broken'])} bonds "
          "broken); the coupler stops the run"),
         f"{end} s, {_count(eroded)} eroded"),
        ("mean tau_x of the intact top layer; 99.9th percentile elastic / rigid",
         (f"{loads['elastic']['tau_x']['mean']:.2f} Pa; "
          f"{loads['tau_x_p99.9_ratio_elastic_rigid']:.2f}"),
         (f"mean {thesis.STRESS_RATIO_BEFORE_RUPTURE:g} of the rigid wall's; rare events \"almost "
          f"doubled\" (about {thesis.PEAK_STRESS_RATIO:g})")),
        ((f"erosion law on the region found ({_region(region['region'])}, {region['bins']} "
          "time bins)"),
         f"{'determined' if fit['determined'] else 'not determined'}: {law_text}",
         (f"tau_c = {thesis.TAU_C[0]} +- {thesis.TAU_C[1]} Pa, k_d = "
          f"{_pm(*thesis.K_D, digits=2)} m^2 s/kg")),
        ("windows' wall time",
         f"{law['wall_s_windows']:.0f} s ({law['core_hours']:.2f} core-hours)", ""),
    ]


def erosion_reduced(record: str) -> Callable[[dict], str]:
    """The renderer of the report ``report.json`` of the run whose record in
    ``erosion_law.json`` is named ``record``: the key numbers against the thesis's."""

    def render(report: dict) -> str:
        law = named(json.loads((RECORDS / LAW).read_text())["records"], record)
        for key, value in law["run"].items():
            if report["run"].get(key) != value:
                raise ValueError(f"{LAW} record {record!r} is another run than the report's "
                                 f"{report['run']['run_dir']}: {key} {value!r} against "
                                 f"{report['run'].get(key)!r}")
        rows = ["| quantity | this run | thesis |", "|---|---|---|"] + [
            f"| {q} | {this} | {theirs} |" for q, this, theirs in _rows(report, law)]
        return "\n".join(rows) + (
            f"\n\nWritten by `erosim report {report['run']['run_dir']}` (its report.json, "
            f"copied to benchmarks/results/report_erosion_reduced/); the windows' wall time by "
            f"`{law['command']}`; the thesis's values from `coupler/thesis.py`.")

    return render
