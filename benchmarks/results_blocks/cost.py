"""The cost and solver-settings blocks: a coupled step against a bare one
(``cost.json``), the fluid's linear-solver settings (``solver_settings.json``)."""

from __future__ import annotations

from collections.abc import Callable

from results_blocks.common import short, written_by

#: the configurations of ``cost.json`` and their rows' labels
COST_CONFIGURATIONS = (("bare", "bare"), ("option_file", "option, markers from a file"),
                       ("at_rest", "coupled spin-up, markers at rest"),
                       ("serial", "serial-explicit"), ("parallel", "parallel-explicit"))


def coupled_cost(mesh: str, per_round: bool) -> Callable[[dict], str]:
    """A coupled step's cost against a bare one on one mesh of ``cost.json`` (``meshes.<mesh>``):
    per configuration the median core-us per cell-step, the ratio to bare (each round's, or
    the median) and the coupled window's split."""
    def render(data: dict) -> str:
        m = data["meshes"][mesh]
        configurations = m["configurations"]
        steps = next(c["rounds"][0]["window_steps"] for c in configurations.values()
                     if "window_split_s" in c)
        if per_round:
            head = ("core-us per cell-step (median) | x bare, rounds "
                    + " / ".join(str(i + 1) for i in range(m["rounds"])))
        else:
            head = "core-us per cell-step | x bare"
        rows = [(f"| configuration | {head} | window split [ms per {steps}-step window]: "
                 "solver / forcing / predictor / exchange / waiting / solid / coupler |"),
                "|---|---|---|---|"]
        for key, label in COST_CONFIGURATIONS:
            c = configurations[key]
            if key == "bare":
                ratio = "1"
            elif per_round:
                ratio = " / ".join(f"{r['ratio_to_bare']:.2f}" for r in c["rounds"])
            else:
                ratio = f"{c['ratio_to_bare']:.2f}"
            split = c.get("window_split_s")
            parts = " / ".join(f"{1e3 * split[k]:.1f}" for k in (
                "fluid_solver", "option_forcing", "option_predictor", "exchange", "waiting",
                "solid", "coupler")) if split else "-"
            rows.append(f"| {label} | {c['core_us_per_cell_step']:.2f} | {ratio} | {parts} |")
        command = m.get("measured_by", {}).get("command", data["command"])
        return "\n".join(rows) + f"\n\n{written_by(command)}"

    return render


#: the settings of ``solver_settings.json`` (``settings``), their rows' labels and what the row
#: adds to its accuracy and its iterations
SOLVER_SETTINGS = (
    ("before", ("earlier: pFinal relTol 0, U 1e-9, a residual check per sweep, corrected "
                "Laplacians"), "", ""),
    ("u_tol_1e-6", "U to 1e-6", "", ""),
    ("p_final_reltol_0.05", "last pressure corrector to relTol 0.05", "", ""),
    ("orthogonal", "orthogonal Laplacians alone",
     " (the same field as the earlier: the same discretisation)", ""),
    ("template", "both, two sweeps per residual check, orthogonal Laplacians (the template now)",
     "", " (in pairs)"),
    ("no_momentum_predictor", "no momentum predictor", "", ""))


def solver_settings(data: dict) -> str:
    """The fluid's linear-solver settings against the earlier template's
    (``solver_settings.json``, ``settings``): accuracy against the converged run, over the
    time-step error, and the iterations per step."""
    rows = [("| setting (from the earlier template) | rms dU / U_b | / time-step error | "
             "p cycles, U sweeps per step |"), "|---|---|---|---|"]
    for key, label, note, sweeps_note in SOLVER_SETTINGS:
        r = data["settings"][key]
        its = r["iterations_per_step"]
        u = [its[c] for c in ("Ux", "Uy", "Uz") if c in its]
        sweeps = f"{sum(u):.1f}" if u else "-"
        rows.append(f"| {label} | {short(r['rms_difference_to_reference'])}{note} | "
                    f"{short(r['difference_over_time_step_error'])} | {its['p']:.1f}, "
                    f"{sweeps}{sweeps_note} |")
    return "\n".join(rows) + f"\n\n{written_by(data['command'])}"
