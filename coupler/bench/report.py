"""The benchmark's outputs: bench.json, the scaling chart and summary.md (tables, the
recommended settings for a requested accuracy)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import SCHEMA
from . import charts
from .analysis import DETECTED, STABLE, UNDETECTED, recommend

__all__ = ["STABILITY_PARTS", "outcome_counts", "recommendations", "write_outputs"]

def scene_defaults() -> dict[str, Any]:
    """The scene defaults the recommendations are compared with, read from the scene schema
    (:data:`coupler.scene.SCHEMA`), so a changed default shows in the next bench record."""
    plate, coupling, solid = (SCHEMA[s] for s in ("plate", "coupling", "solid"))
    return {"cells per channel height": "scene-specific",
            "multidirect iterations": plate["iterations"].default,
            "window": f"{coupling['window_steps'].default} steps, {coupling['scheme'].default}",
            "solid step": (f"{solid['integrator'].default}, safety_factor "
                           f"{solid['safety_factor'].default:g}"),
            "horizon ratio": (f"m = {solid['horizon_ratio'].default:g}, "
                              f"{solid['calibration'].default}")}


# the horizon ratio's cost is that of a 3D plate at the same step fraction


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def scaling_figure(results: dict[str, Any], path: Path) -> Path | None:
    cells, particles, mpi = (results.get(k) for k in
                             ("scaling_cells", "scaling_particles", "scaling_mpi"))
    if not (cells or particles or mpi):
        return None
    fig, axes = charts.figure(3, width=4.3)
    if cells:
        rows = cells["rows"]
        charts.scaling_chart(axes[0], [r["cells"] for r in rows],
                             [r["seconds_per_step"] for r in rows], cells["exponent"],
                             cells["prefactor"], "cells", "wall time per fluid step [s] (median)",
                             "fluid (pimpleFoam, 1 rank)")
    if particles:
        rows = particles["rows"]
        charts.scaling_chart(axes[1], [r["particles"] for r in rows],
                             [r["seconds_per_step"] for r in rows], particles["exponent"],
                             particles["prefactor"], "particles", "wall per solid step [s]",
                             "solid (Verlet, m = 2, 1 thread)")
    if mpi:
        rows = mpi["rows"]
        ax = axes[2]
        ax.bar([str(r["ranks"]) for r in rows], [r["core_us_per_cell_step"] for r in rows],
               color=["tab:blue", "tab:orange"])
        for i, r in enumerate(rows):
            ax.annotate(f"{r['wall_s_per_step'] * 1e3:.1f} ms/step", (i, r["core_us_per_cell_step"]),
                        ha="center", va="bottom", fontsize=8)
        ax.set_xlabel("MPI ranks")
        ax.set_ylabel("cost [core-us per cell and step]")
        ax.set_title(f"fluid, {rows[0]['cells']} cells: speed-up {mpi['speedup']:.2f}\n"
                     "(2 cores shared with other runs)", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    return charts.save(fig, path)


def recommendations(results: dict[str, Any]) -> list[dict[str, Any]]:
    """For each knob and requested accuracy, the cheapest measured setting (or none)."""
    rows, defaults = [], scene_defaults()

    def add(knob: str, measure: str, points: list[dict], targets: tuple[float, ...],
            describe, error_key: str = "error") -> None:
        for target in targets:
            best = recommend(points, target, error_key=error_key)
            rows.append({"knob": knob, "measure": measure, "target": target,
                         "setting": describe(best) if best else "none measured reaches it",
                         "cost": best["cost"] if best else None, "default": defaults[knob]})

    if r := results.get("resolution"):
        add("cells per channel height", "laminar profile error / u_c", r["points"],
            (1e-2, 1e-3, 3e-4), lambda p: f"{p['cells_per_height']} cells per h_c")
    if r := results.get("multidirect"):
        add("multidirect iterations", "no-slip residual / U_b", r["points"], (2e-2, 1e-2, 5e-3),
            lambda p: f"N_s = {p['iterations']}", error_key="residual")
    if r := results.get("window"):
        for plate in dict.fromkeys(p["plate"] for p in r["speed"]):
            pts = [p for p in r["speed"] if p["plate"] == plate]
            add("window", f"displacement error, {plate.split(',')[0]} plate", pts, (0.05, 0.3),
                lambda p: f"{p['window_steps']} steps, {p['scheme']}",
                error_key="error_displacement")
    if r := results.get("solid_step"):
        add("solid step", "displacement error of an undamped plate", r["points"],
            (1e-2, 3e-3, 1e-3), lambda p: f"{p['integrator']}, safety_factor {p['safety_factor']:g}")
    if r := results.get("horizon"):
        add("horizon ratio", "|u / (tau h / G) - 1|", r["points"], (0.05, 0.1),
            lambda p: f"m = {p['m']}, {p['calibration']}, {p['layers']} layers")
    return rows


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def summary_markdown(results: dict[str, Any], meta: dict[str, Any]) -> str:
    lines = [f"# erosim bench ({'quick' if meta['quick'] else 'full'}), {meta['date']}", "",
             (f"Total {meta['total_wall_s']:.0f} s on {meta['cores']} cores (load average at the "
             f"end {meta['load_average_at_end'][0]:.2f}). Cost: {meta['cost_unit']}."), ""]
    for rerun in meta.get("reruns", []):
        lines += [(f"Parts {', '.join(rerun['parts'])} re-run on {rerun['date']} "
                  f"({rerun['total_wall_s']:.0f} s, {rerun['command']})."), ""]
    speed = {"resolution": ("cells_per_height", "error"),
             "multidirect": ("iterations", "residual"),
             "solid_step": ("safety_factor", "error"), "horizon": ("m", "error")}
    for name, (knob, err) in speed.items():
        if r := results.get(name):
            lines += [f"## {name}", "", f"| series | {knob} | cost | {err} |", "|---|---|---|---|"]
            for p in r["points"]:
                series = p.get("series", p.get("integrator", "laminar IBM plate, 32 cells"))
                lines.append(f"| {series} | {p[knob]} | {_fmt(p['cost'])} | {_fmt(p[err])} |")
            lines.append("")
    counts = outcome_counts(results)
    if counts:
        lines += ["## stability verdicts", "",
                  ("Stable: bounded by the bench's own measure (the solid's energy, the plate's "
                  "displacement and its motion per window over the last quarter of the run "
                  "against the first); detected: stopped by the code's own check; missed by the checks: "
                  "unbounded by that measure with no check stopping it."), "",
                  f"| part | {STABLE} | {DETECTED} | {UNDETECTED} |", "|---|---|---|---|"]
        lines += [f"| {name} | {c[STABLE]} | {c[DETECTED]} | {c[UNDETECTED]} |"
                  for name, c in counts.items()]
        lines.append("")
    if r := results.get("window"):
        lines += ["## window", "", ("| plate | scheme | window steps | status | cost | "
                  "displacement error | load error |"), "|---|---|---|---|---|---|---|"]
        for p in r["points"]:
            m = p["metrics"]
            lines.append(f"| {p['plate']} | {p['scheme']} | {p['window_steps']} | {p['status']} "
                         f"| {_fmt(m.get('cost', ''))} | {_fmt(m.get('error_displacement', ''))} "
                         f"| {_fmt(m.get('error_load', ''))} |")
        lines.append("")
    for name, knob, row in (("stability_solid_step", "dt_over_bound", "integrator"),
                            ("stability_damping", "damping", "row"),
                            ("stability_courant", "max_courant", "flow"),
                            ("stability_density", "density_ratio", "row")):
        if r := results.get(name):
            lines += [f"## {name}", "", f"| {row} | {knob} | status | message |", "|---|---|---|---|"]
            for p in r["points"]:
                lines.append(f"| {p[row].replace(chr(10), ' ')} | {p[knob]:g} | {p['status']} | "
                             f"{(p['error'] or p['reason'])[:120]} |")
            lines.append("")
    for name, size in (("scaling_cells", "cells"), ("scaling_particles", "particles")):
        if r := results.get(name):
            lines += [f"## {name}: cost ~ N^{r['exponent']:.3f}", "",
                      f"| {size} | s per step |", "|---|---|"]
            lines += [f"| {row[size]} | {row['seconds_per_step']:.3g} |" for row in r["rows"]]
            lines.append("")
    if r := results.get("scaling_mpi"):
        lines += [f"## scaling_mpi: speed-up {r['speedup']:.2f}", "",
                  "| ranks | wall per step [s] | core-us per cell-step |", "|---|---|---|"]
        lines += [f"| {row['ranks']} | {row['wall_s_per_step']:.3g} | "
                  f"{row['core_us_per_cell_step']:.3g} |" for row in r["rows"]]
        lines.append("")
    if r := results.get("cost"):
        lines += [(f"## cost: {r['mesh']} mesh, {r['cells']} cells, {r['ranks']} ranks, "
                   f"{r['steps_timed']} steps timed after {r['steps_discarded']}"), "",
                  "| configuration | core-us per cell-step | x bare | waiting [s per window] |",
                  "|---|---|---|---|"]
        for name, c in r["configurations"].items():
            waiting = c.get("window_split_s", {}).get("waiting")
            lines.append(f"| {name} | {c['core_us_per_cell_step']:.3g} | "
                         f"{c['ratio_to_bare']:.3g} | "
                         f"{'-' if waiting is None else f'{waiting:.3g}'} |")
        lines.append("")
    rec = recommendations(results)
    if rec:
        lines += ["## recommended settings (cheapest measured setting reaching the target)", "",
                  "| knob | measure | target | cheapest setting | cost | scene default |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {x['knob']} | {x['measure']} | {x['target']:g} | {x['setting']} | "
                  f"{_fmt(x['cost']) if x['cost'] is not None else '-'} | {x['default']} |"
                  for x in rec]
        lines.append("")
    return "\n".join(lines)


STABILITY_PARTS = ("window", "stability_solid_step", "stability_damping", "stability_courant",
                   "stability_density")


def outcome_counts(results: dict[str, Any]) -> dict[str, dict[str, int]]:
    """Per stability part in ``results``: how many runs were stable, detected, undetected."""
    return {name: {status: sum(p["status"] == status for p in results[name]["points"])
                   for status in (STABLE, DETECTED, UNDETECTED)}
            for name in STABILITY_PARTS if name in results}


def write_outputs(output: Path, results: dict[str, Any], meta: dict[str, Any]) -> list[Path]:
    """bench.json, scaling.png, summary.md; returns every file of ``output``."""
    scaling_figure(results, output / "scaling.png")
    data = {"meta": meta, "results": results, "recommendations": recommendations(results),
            "outcome_classes": [STABLE, DETECTED, UNDETECTED],
            "outcome_counts": outcome_counts(results)}
    (output / "bench.json").write_text(json.dumps(_plain(data), indent=1) + "\n")
    (output / "summary.md").write_text(summary_markdown(results, meta) + "\n")
    return sorted(p for p in output.iterdir() if p.is_file())
