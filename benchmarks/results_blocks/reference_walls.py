"""The wall reference's blocks (``wall_reference.json``): immersed walls against
body-fitted ones through G, and body-fitted walls against the resolved wall."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from results_blocks.common import written_by


def wall_reference(name: str) -> Callable[[dict], str]:
    """A comparison of ``wall_reference.json``: each run's G with its statistics and cost, and
    the ratio."""
    def render(data: dict) -> str:
        record = data["records"][name]
        header = ("| run | span [T0] | G | sd / G | integral time [T0] | standard error | "
                  "core-hours |")
        rows = [header, "|---|---|---|---|---|---|---|"]
        for key, label in (("immersed", "two immersed plates"),
                           ("body_fitted", "body-fitted walls")):
            r = record["runs"][key]
            rows.append(f"| {label} (`{Path(r['scene']).name}`) | {r['span'][0]:.0f}-"
                        f"{r['span'][1]:.0f} | {r['mean']:.5g} | {r['sd'] / r['mean']:.1%} | "
                        f"{r['integral_time']:.2f} | {r['relative_error']:.2%} | "
                        f"{r['core_hours']:.2f} |")
        rows.append(f"| **ratio** | | **{record['ratio']:.4f} +- {record['standard_error']:.4f}**"
                    f" | | | {record['standard_error'] / record['ratio']:.2%} | |")
        commands = [record["runs"][k]["command"] for k in ("immersed", "body_fitted")]
        text = "\n".join(rows)
        layers = record.get("interior_layers")
        if layers:
            text += ("\n\nInside the plates, the plane-mean u / U_b of each cell layer from the "
                     f"faces down ({len(layers['times'])} written times): " + ", ".join(
                         f"{m:+.4f} +- {e:.4f}" for m, e in zip(layers["mean"],
                                                                 layers["standard_error"])))
        runs = "; ".join(f"`{c}`" for c in commands)
        command = record.get("command") or (  # the first records named no command
            f"python benchmarks/wall_reference.py compare {record['runs']['immersed']['case']} "
            f"{record['runs']['body_fitted']['case']} --from {record['from_T0']:g} --name {name}")
        return f"{text}\n\nThe runs: {runs}. " + written_by(command)

    return render


def wall_ratios(names: tuple[str, ...]) -> Callable[[dict], str]:
    """Several comparisons of ``wall_reference.json`` in one table: each immersed run's G over
    its reference's, with the spans and the command of each record."""
    def render(data: dict) -> str:
        rows = [("| immersed walls | span [T0] | reference | span [T0] | G ratio | from 1 "
                 "[standard errors] |"), "|---|---|---|---|---|---|"]
        commands = []
        for name in names:
            record = data["records"][name]
            a, b = record["runs"]["immersed"], record["runs"]["body_fitted"]
            rows.append(f"| `{Path(a['scene']).name}` | {a['span'][0]:.0f}-{a['span'][1]:.0f} | "
                        f"`{Path(b['scene']).name}` | {b['span'][0]:.0f}-{b['span'][1]:.0f} | "
                        f"{record['ratio']:.3f} +- {record['standard_error']:.3f} | "
                        f"{(record['ratio'] - 1) / record['standard_error']:+.1f} |")
            commands.append(f"`{record['command']}`")
        return "\n".join(rows) + "\n\nWritten by " + "; ".join(commands) + "."

    return render


def body_fitted_grids(name: str) -> Callable[[dict], str]:
    """Body-fitted channels of one fluid on several grids (``wall_reference.json``,
    ``body_fitted``): each G against the resolved wall's."""
    def render(data: dict) -> str:
        record = data["body_fitted"][name]
        dns = record["dns"]
        rows = [("| run | wall cell [wall units] | span [T0] | G | standard error | "
                 "G / resolved wall's | core-hours |"), "|---|---|---|---|---|---|---|"]
        for r in record["runs"]:
            rows.append(f"| `{Path(r['scene']).name}` | {r['wall_cell_plus']:.1f} | "
                        f"{r['span'][0]:.0f}-{r['span'][1]:.0f} | {r['mean']:.5g} | "
                        f"{r['relative_error']:.2%} | {r['over_dns']:.3f} | "
                        f"{r['core_hours']:.2f} |")
        anchor = dns["anchor"]
        text = "\n".join(rows) + (
            f"\n\nThe resolved wall: Re_tau {dns['re_tau']:.1f} at Re_b "
            f"{dns['reynolds_bulk']:g}, G = {dns['G']:.5g}, from Moser, Kim & Mansour's Re_tau "
            f"{anchor['re_tau']:g} at the Re_b {anchor['reynolds_bulk']:.0f} of their mean "
            f"profile scaled as Re_b^0.88 (Pope's fit gives Re_tau {dns['pope_fit_re_tau']:.1f}).")
        runs = "; ".join(f"`{r['command']}`" for r in record["runs"])
        return f"{text}\n\nThe runs: {runs}. " + written_by(record["command"])

    return render


def resolved_ratios(names: tuple[str, ...]) -> Callable[[dict], str]:
    """Comparisons of ``wall_reference.json`` against the resolved wall (``compare RUN
    resolved``): each run's G over the resolved wall's, which has no statistical error, and the
    scaling's systematic difference from Pope's fit."""
    def render(data: dict) -> str:
        rows = [("| walls | run | span [T0] | G | standard error | G / resolved wall's | from 1 "
                 "[standard errors] | core-hours |"), "|---|---|---|---|---|---|---|---|"]
        commands, dns = [], None
        for name in names:
            record = data["records"][name]
            a, dns = record["runs"]["immersed"], record["runs"]["body_fitted"]["dns"]
            rows.append(f"| {name} | `{Path(a['scene']).name}` | {a['span'][0]:.0f}-"
                        f"{a['span'][1]:.0f} | {a['mean']:.5g} | {a['relative_error']:.2%} | "
                        f"{record['ratio']:.3f} +- {record['standard_error']:.3f} | "
                        f"{(record['ratio'] - 1) / record['standard_error']:+.1f} | "
                        f"{a['core_hours']:.2f} |")
            commands.append(f"`{record['command']}`")
        text = "\n".join(rows) + (
            f"\n\nThe resolved wall: G = {dns['G']:.5g} (Re_tau {dns['re_tau']:.1f} at Re_b "
            f"{dns['reynolds_bulk']:g}, Moser, Kim & Mansour's {dns['anchor']['re_tau']:g} at "
            f"Re_b {dns['anchor']['reynolds_bulk']:.0f} scaled as Re_b^0.88); Pope's fit "
            f"0.09 Re_b^0.88 gives a G {dns['systematic']:+.2%} from it.")
        runs = "; ".join(f"`{data['records'][n]['runs']['immersed']['command']}`" for n in names)
        return f"{text}\n\nThe runs: {runs}.\n\nWritten by " + "; ".join(commands) + "."

    return render
