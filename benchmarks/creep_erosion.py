"""The damped plate alone under a steady, uniform stress: what sets its erosion rate.

The erosion law's plate (``channel_erosion_law.toml``'s [solid]: E = 50 Pa, rho_s = 5000
kg/m^3, G0 = 3.3e-4 J/m^2, m = 2, continuum calibration, 5 + 2 layers of dx = 2.5 mm, split
damping) as a periodic patch of columns, with no fluid. Each column's top particle (its
highest that has not left) carries the stress tau as the body load tau / dx along x: the
traction over the cell's plan area, over the particle's volume, which is what the markers
give the top layer on the fluid's lattice. The plate is stepped with its damping c; every
window (the law scene's solid window) the fragments that no intact bond joins to the anchors
detach (as in the coupled runs). Per case: the solid time of the first broken bond and of each
layer's departure (the mean depth passing 1, 2, 3 dx), and the rate v = 2 dx / (t_3 - t_1),
the steady pace past the onset.

The flow's fluctuations and the eroded surface's form drag are left out on purpose: this is
the plate's own answer to a steady stress, its static strength (below which nothing leaves)
and its creep (how fast it goes above). ``--quick`` runs three cases.

Command: ``python benchmarks/creep_erosion.py`` (``benchmarks/results/creep_erosion.json``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.scene import load_scene
from peridynamics.body import Body
from peridynamics.build import material_from, solid_from

SCENE = ROOT / "workflows" / "scenes" / "channel_erosion_law.toml"
OUT = ROOT / "benchmarks" / "results" / "creep_erosion.json"
#: columns of the periodic patch along x and y
COLUMNS = 8
#: layers that must leave: the rate is taken between the first and the third
LAYERS = 3


def _solid_section(scene: dict, c: float, spacing: float) -> dict:
    """The law scene's [solid] with damping c, on a lattice of ``spacing`` with the same s0
    (G0 scales with the horizon, as ``channel_erosion_law_56.toml`` has it)."""
    base_spacing = (scene["plate"]["height"] * scene["units"]["length"]
                    / scene["plate"]["solid_layers"])
    solid = dict(scene["solid"])
    solid["damping"] = c
    solid["fracture_energy"] = solid["fracture_energy"] * spacing / base_spacing
    return solid


def run_case(scene: dict, tau: float, c: float, spacing: float, layers: int, window: float,
             t_max: float) -> dict:
    """One plate of the law scene's material (``scene``: its values) under ``tau`` [Pa] with
    damping ``c``; ``layers`` free + the scene's anchored ones."""
    solid_cfg = _solid_section(scene, c, spacing)
    material = material_from(solid_cfg, spacing)
    anchored = int(solid_cfg["anchored_layers"])
    nz = layers + anchored
    body = Body.box((COLUMNS, COLUMNS, nz), spacing, periodic=(True, True, False),
                    anchored_layers=anchored)
    solid = solid_from(body, material, solid_cfg)
    site = body.lattice_index  # (n, 3) integer lattice sites
    column = site[:, 0] * COLUMNS + site[:, 1]
    level = site[:, 2]
    free = ~solid.anchored
    n_free_columns = COLUMNS * COLUMNS
    load = np.zeros((body.n_particles, 3))
    first_bond = None
    passed: list[float] = []
    t = 0.0
    while t < t_max and len(passed) < LAYERS:
        load[:] = 0.0
        alive = ~solid.eroded & free
        if not alive.any():
            break
        top = np.full(n_free_columns, -1)
        np.maximum.at(top, column[alive], level[alive])
        topmost = alive & (level == top[column])
        load[topmost, 0] = tau / spacing
        solid.set_loads(load)
        solid.advance(window)
        solid.detach_fragments()
        t += window
        if first_bond is None and solid.bonds_broken > 0:
            first_bond = t
        depth = (solid.eroded & free).sum() / n_free_columns  # in layers
        while len(passed) < LAYERS and depth >= len(passed) + 1:
            passed.append(t)
    out = {"tau_Pa": tau, "damping": c, "spacing_m": spacing, "free_layers": layers,
           "critical_stretch": material.critical_stretch, "t_max_s": t_max,
           "first_broken_bond_s": first_bond, "layer_gone_s": passed,
           "bonds_broken": int(solid.bonds_broken), "time_step_s": solid.time_step}
    if len(passed) >= LAYERS:
        out["v_m_s"] = (LAYERS - 1) * spacing / (passed[-1] - passed[0])
        out["v_over_tau"] = out["v_m_s"] / tau
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="three cases only")
    ap.add_argument("--t-max", type=float, default=60.0, help="solid time per case [s]")
    ap.add_argument("-o", "--output", type=Path, default=OUT)
    args = ap.parse_args(argv)
    scene = load_scene(SCENE).values
    dx40 = scene["plate"]["height"] * scene["units"]["length"] / scene["plate"]["solid_layers"]
    dx56 = dx40 * 5 / 7
    window = 0.0108  # the law scene's solid window at U0 = 0.5 m/s [s]
    c0 = float(scene["solid"]["damping"])
    cases = [(tau, c0, dx40, 5) for tau in (1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.75, 2.0, 2.5, 3.0,
                                            4.0, 5.0)]
    cases += [(tau, c, dx40, 5) for c in (0.5 * c0, 2.0 * c0) for tau in (2.0, 3.0)]
    cases += [(tau, c0, dx56, 7) for tau in (1.0, 1.25, 1.5, 2.0, 3.0)]
    if args.quick:
        cases = [(3.0, c0, dx40, 5), (3.0, 0.5 * c0, dx40, 5), (3.0, c0, dx56, 7)]
    rows = []
    for tau, c, dx, layers in cases:
        wall = time.perf_counter()
        row = run_case(scene, tau, c, dx, layers, window, args.t_max)
        row["wall_s"] = time.perf_counter() - wall
        rows.append(row)
        v = row.get("v_m_s")
        print(f"tau = {tau:5.2f} Pa  c = {c:.3g}  dx = {dx * 1e3:.3g} mm: first bond "
              f"{row['first_broken_bond_s']}, layers gone at "
              f"{[round(x, 2) for x in row['layer_gone_s']]} s, "
              + (f"v = {v:.3g} m/s, v / tau = {row['v_over_tau']:.3g}" if v is not None else
                 f"no steady erosion in {args.t_max:g} s")
              + f" ({row['wall_s']:.0f} s)", flush=True)
    record = {"what": "the law scene's damped plate alone under a steady uniform stress",
              "command": "python benchmarks/creep_erosion.py" + (" --quick" if args.quick
                                                                  else ""),
              "columns": COLUMNS, "window_s": window, "cases": rows,
              "units": "tau: Pa, v: m/s, damping: kg/(m^3 s), v_over_tau: m^2 s/kg"}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
