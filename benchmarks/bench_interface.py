"""The laminar optimum of ``[plate] interface_offset``: where a rigid IBM plate's stress equals
the analytic wall's, per grid and per forcing (real pimpleFoam, laminar channel at Re 20).

The plate (h_p = 0.125, a whole number of cells) lies under a channel of height 1 at bulk
velocity 1, so a wall at the plate's top face h_p carries tau = 6 nu U_b / H exactly. The
plate's stress is what holds the fluid back below it, (F_plate + tau_bottom A) / A, from the
box's momentum balance (``coupler.immersed_wall.budget``, closed to 1e-10 in every run). For each
number of cells per height and each forcing (``--marker-layers``: 1 = the top layer, as a
coupled plate at rest with ``[coupling] marker_layers = 1``; 0 = every layer, the rigid plate
of a scene), the offset is found by the secant method from 0 and -0.5 until the stress is
within 1e-3 of the analytic one. Each run also records the bottom wall's share and the
largest plane-mean velocity two or more cells below the top marker layer.

Usage::

    python benchmarks/bench_interface.py [--cells 32,48] [--marker-layers 1,0] [--max-courant 0.9]
    python benchmarks/bench_interface.py --fit-only   # the optima against D = nu dt / dx^2

JSON: ``benchmarks/results/interface_laminar.json`` (kept across calls): per
``"<cells>_<layers>_co<max_courant>"`` the command, the runs
(offset, stress ratio, top-wall ratio, imbalance, bottom share, interior velocity) and the
``optimum`` offset.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from coupler.exchange.protocol import write_marker_file
from coupler.foam.case import MARKER_FILE, write_case
from coupler.foam.rigid_plate import plate_markers
from coupler.foam.run import run_case
from coupler.immersed_wall.budget import momentum_balance, plate_layers
from coupler.scene import scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
RE = 20.0
H_P = 0.125


def plate_run(cells: int, marker_layers: int, offset: float, folder: Path,
              courant: float = 0.9) -> dict:
    """One steady laminar run; its balance, stresses and interior."""
    dx = 1.0 / cells
    nx, ny = round(0.25 / dx), round(0.125 / dx)
    layers = round(H_P / dx)
    scene = scene_from_dict({
        "scene": {"name": f"interface-{cells}-{marker_layers}"},
        "domain": {"lx": nx * dx, "ly": ny * dx, "lz": 1 + H_P, "nx": nx, "ny": ny,
                   "nz": cells + layers},
        "flow": {"reynolds_bulk": RE, "initial": "laminar"},
        "time": {"end_time": 20.0, "max_courant": courant, "max_dt": 0.05,
                 "write_interval": 10.0},
        "plate": {"enabled": True, "height": H_P, "iterations": 16, "interface_offset": offset},
    })
    case = folder / f"c{cells}_m{marker_layers}_o{offset:+.4f}_co{courant:g}"
    write_case(scene, case)
    write_marker_file(case / MARKER_FILE, plate_markers(scene, marker_layers or None))
    start = time.perf_counter()
    run_case(case, stream=None)
    b = momentum_balance(case)
    p = plate_layers(case)
    exact = 6.0 * scene.nu  # 6 nu U_b / H, H = 1
    top = p.plate_layers - 1
    return {"offset": offset, "lower_over_analytic": b.lower_stress / exact,
            "top_over_analytic": b.top_stress / exact, "gradient": b.gradient,
            "imbalance": b.imbalance, "bottom_share": b.bottom_share,
            "top_marker_cell_u": float(p.mean[top, 0]),
            "interior_max_u": float(np.abs(p.mean[: top - 1, 0]).max()),
            "seconds": time.perf_counter() - start}


def optimum(cells: int, marker_layers: int, folder: Path, courant: float,
            tolerance: float = 1e-3) -> dict:
    """Secant on lower_over_analytic - 1 from offsets 0 and -0.5."""
    runs = [plate_run(cells, marker_layers, o, folder, courant) for o in (0.0, -0.5)]
    for _ in range(4):
        (a, fa), (b, fb) = ((r["offset"], r["lower_over_analytic"] - 1) for r in runs[-2:])
        if abs(fb) < tolerance:
            break
        runs.append(plate_run(cells, marker_layers, b - fb * (b - a) / (fb - fa), folder,
                              courant))
        print(f"  {cells} cells, marker layers {marker_layers}: offset "
              f"{runs[-1]['offset']:+.4f} -> {runs[-1]['lower_over_analytic']:.5f}", flush=True)
    best = min(runs, key=lambda r: abs(r["lower_over_analytic"] - 1))
    return {"runs": runs, "optimum": best["offset"],
            "optimum_lower_over_analytic": best["lower_over_analytic"]}


def viscous_fit(out: dict) -> dict:
    """The optima against the viscous number of the step, D = nu dt / dx^2 = nu Co / (1.5 dx)
    (the centreline's 1.5 U_b sets the step at the Courant number Co): a least-squares line."""
    points = []
    for key, value in out.items():
        if isinstance(value, dict) and "optimum" in value:
            cells, _, courant = key.split("_")
            points.append((float(courant[2:]) * int(cells) / (1.5 * RE), value["optimum"]))
    d, o = (np.array(v) for v in zip(*points, strict=True))
    (intercept, slope), *_ = np.linalg.lstsq(np.column_stack([np.ones_like(d), d]), o,
                                             rcond=None)
    return {"intercept": float(intercept), "slope": float(slope), "points": len(points),
            "max_residual": float(np.abs(intercept + slope * d - o).max())}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cells", default="32,48", help="cells per channel height")
    parser.add_argument("--marker-layers", default="1,0",
                        help="forced layers: 1 = top layer, 0 = every layer")
    parser.add_argument("--max-courant", type=float, default=0.9,
                        help="[time] max_courant of the runs (the tests' 0.9)")
    parser.add_argument("--fit-only", action="store_true",
                        help="only refit the optima of the JSON against the viscous number")
    args = parser.parse_args()
    path = RESULTS / "interface_laminar.json"
    out = json.loads(path.read_text()) if path.is_file() else {}  # other grids' results kept
    out.update({"reynolds_bulk": RE, "plate_height": H_P})
    command = ("python benchmarks/bench_interface.py --cells "
               f"{args.cells} --marker-layers {args.marker_layers} --max-courant "
               f"{args.max_courant:g}")
    with tempfile.TemporaryDirectory(prefix="erosim_interface_") as tmp:
        for cells in ([] if args.fit_only else (int(c) for c in args.cells.split(","))):
            for layers in (int(m) for m in args.marker_layers.split(",")):
                result = optimum(cells, layers, Path(tmp), args.max_courant)
                out[f"{cells}_{layers}_co{args.max_courant:g}"] = {**result, "command": command}
                print(f"{cells} cells per height, marker layers {layers}: optimum offset "
                      f"{result['optimum']:+.3f} (stress / analytic "
                      f"{result['optimum_lower_over_analytic']:.4f})", flush=True)
    out["optimum_vs_viscous_number"] = fit = viscous_fit(out)
    print(f"optimum offset = {fit['intercept']:+.3f} {fit['slope']:+.3f} D over "
          f"{fit['points']} optima (largest residual {fit['max_residual']:.3f})")
    RESULTS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
