"""The solid's and the damping's blocks: the quasi-static plate's linear solves
(``quasi_static_solvers.json``), the damping's regimes (``erosion_regimes.json``), the
bond stretch by depth (``stretch_by_depth.json``)."""

from __future__ import annotations

from results_blocks.common import written_by


def quasi_static_solvers(data: dict) -> str:
    """The linear solves of the quasi-static plate (``quasi_static_solvers.json``): each
    solver's iterations, wall time and residual from zero and warm."""
    rows = ["| solver | loads | iterations | wall [s] | residual |", "|---|---|---|---|---|"]
    for name, solver in data["solvers"].items():
        for run in solver["runs"]:
            rows.append(f"| {name} | {run['case']} | {run['iterations']} | "
                        f"{run['wall_s']:.2f} | {run['residual']:.1e} |")
    return "\n".join(rows) + f"\n\n{written_by(data['command'])}"


def damping_regimes(data: dict) -> str:
    """The damping's regimes side by side (``erosion_regimes.json``), as the script prints
    them."""
    from erosion_regimes import table

    return f"{table(data)}\n\n{written_by(data['command'])}"


#: the plates of ``stretch_by_depth.json`` (each record's ``label``), their rows' labels (with
#: the record's s0 and solid time filled in) and their free (unanchored) layers
STRETCH_PLATES = (
    ("channel_erosion_reduced.toml (Phic = 1000, 40 cells), window 1900",
     "the thesis's lattice, 12 + 2 layers (2.4 per fluid cell), thesis G0, at {t:.1f} s", 12),
    (("channel_erosion_reduced.toml with solid_layers = 5 (the fluid's lattice, Phic = 1000, "
      "40 cells), window 650"),
     "the fluid's lattice, 5 + 2 layers, thesis G0 (s0 = {s0:.4f}), at {t:.1f} s", 5))


def stretch_by_depth(data: dict) -> str:
    """The largest bond stretch over s0 per lattice layer, 0 = top (``stretch_by_depth.json``,
    ``records``): layers 0-5, then the range over the free layers below them."""
    shown = 6
    rows = ["| plate | layer 0 | " + " | ".join(str(n) for n in range(1, shown))
            + " | deeper |", "|---|" + "---|" * (shown + 1)]
    commands = []
    for label, row, free in STRETCH_PLATES:
        r = next(r for r in data["records"] if r["label"] == label)
        largest = [layer["max"] for layer in r["layers"]]
        below = largest[shown:free]
        deeper = f"{min(below):.2f}-{max(below):.2f}" if below else "(anchored)"
        rows.append(f"| {row.format(t=r['t_solid_s'], s0=r['critical_stretch'])} | "
                    + " | ".join(f"{x:.2f}" for x in largest[:shown]) + f" | {deeper} |")
        commands.append(f"`{r['command']}`")
    return "\n".join(rows) + "\n\nWritten by " + "; ".join(commands) + "."
