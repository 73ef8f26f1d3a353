"""Where a plate's bonds are most stretched: bond stretch over s0 per lattice layer, from a
coupled run's solid checkpoint.

A bond belongs to the layer of its owner particle (the one that holds it in the CSR list);
layer 0 is the top (the surface the fluid loads), the last ones the anchored rows. For each
layer: the largest stretch, its 99th percentile and its mean, all over the material's critical
stretch s0, and the share of the layer's bonds already broken. Under the flow's shear a plate
breaks first in the layer of the largest ratio; where that is below the surface the plate
breaks under its skin (a delamination), not at its surface grain by grain.

    .venv/bin/python benchmarks/stretch_by_depth.py CHECKPOINT [--output JSON] [--label TEXT]

CHECKPOINT is a solid state file of a run (``RUN/checkpoints/solid_<window>.h5``).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from peridynamics.solid import Solid


def stretch_by_layer(solid: Solid) -> list[dict]:
    """Per layer (0 = top) the stretch statistics over s0 of the bonds its particles own."""
    b = solid.bonds
    i, j = b.owner(), b.partner.astype(np.int64)
    xi = b.bond[:, :3].astype(np.float64) * solid.body.spacing
    length = np.linalg.norm(xi, axis=1)
    eta = solid.displacement[j] - solid.displacement[i]
    stretch = (np.linalg.norm(xi + eta, axis=1) - length) / length
    s0 = solid.material.critical_stretch
    layer_of = solid.body.lattice_index[:, 2].max() - solid.body.lattice_index[:, 2]
    intact = b.bond[:, 3] != 0
    rows = []
    for layer in range(int(layer_of.max()) + 1):
        mine = layer_of[i] == layer
        alive = mine & intact
        s = stretch[alive] / s0
        rows.append({"layer": layer, "bonds": int(mine.sum()),
                     "broken_share": float(1.0 - alive.sum() / max(mine.sum(), 1)),
                     "max": float(s.max()) if s.size else None,
                     "p99": float(np.percentile(s, 99)) if s.size else None,
                     "mean": float(s.mean()) if s.size else None})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--output", type=Path, default=None)
    parser.add_argument("--label", default=None, help="what the checkpoint is (for the JSON)")
    args = parser.parse_args(argv)
    solid = Solid.load(args.checkpoint)
    rows = stretch_by_layer(solid)
    print(f"{args.checkpoint}: t_solid = {solid.time:.4g} s, s0 = "
          f"{solid.material.critical_stretch:.4g}, {solid.bonds_broken} bonds broken")
    print("layer  max/s0  p99/s0  mean/s0  broken")
    for r in rows:
        if r["max"] is not None:
            print(f"{r['layer']:5d}  {r['max']:6.3f}  {r['p99']:6.3f}  {r['mean']:7.4f}  "
                  f"{r['broken_share']:6.1%}")
    if args.output is not None:
        record = {"what": "bond stretch over s0 per lattice layer (0 = top) of a solid state",
                  "command": "python benchmarks/stretch_by_depth.py " + shlex.join(
                      argv if argv is not None else sys.argv[1:]),
                  "label": args.label, "checkpoint": str(args.checkpoint),
                  "t_solid_s": solid.time, "critical_stretch": solid.material.critical_stretch,
                  "bonds_broken": solid.bonds_broken, "layers": rows}
        old = json.loads(args.output.read_text()) if args.output.exists() else {"records": []}
        old["records"] = [r for r in old["records"] if r.get("label") != args.label] + [record]
        args.output.write_text(json.dumps(old, indent=1) + "\n")
        print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
