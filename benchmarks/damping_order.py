"""The split damping's order against the explicit scheme, where both are stable.

A 6 x 6 x 14 plate of the thesis's material (E = 50 Pa, rho_s = 5000 kg/m^3) on the thesis's
spacing, periodic in x and y, 2 anchored layers, released in its shear mode with a seeded rough
field on top; 0.46 s at 1, 1/2, 1/4 and 1/8 of 0.9 x the undamped step, for c = 2e4 and 2e5,
damping explicit and split (``[solid] damping_scheme``), each against an explicit run at 1/64
of that step. Prints the errors (largest displacement difference over the largest
displacement) and the orders between halvings; writes ``benchmarks/results/damping_order.json``.

    python benchmarks/damping_order.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from test_split_damping import plate, vibrating  # the tests' plate and field

DURATION = 0.4608


def main() -> int:
    base = 0.9 * plate(0.0, "explicit").critical_time_step
    out = {"command": "python benchmarks/damping_order.py", "duration_s": DURATION,
           "base_step_s": base, "runs": []}
    for c in (2e4, 2e5):
        reference = plate(c, "explicit", base / 64)
        reference.set_state(velocity=vibrating(reference))
        reference.advance(DURATION)
        scale = np.abs(reference.displacement).max()
        for scheme in ("explicit", "split"):
            errors = []
            for k in (1, 2, 4, 8):
                s = plate(c, scheme, base / k)
                s.set_state(velocity=vibrating(s))
                s.advance(DURATION)
                errors.append(float(np.abs(s.displacement - reference.displacement).max()
                                    / scale))
            orders = [float(np.log2(errors[i] / errors[i + 1])) for i in range(3)]
            out["runs"].append({"damping": c, "scheme": scheme, "step_fractions": [1, 2, 4, 8],
                                "errors": errors, "orders": orders})
            print(f"c = {c:g} {scheme:8s} errors {[f'{e:.3g}' for e in errors]} orders "
                  f"{[f'{o:.2f}' for o in orders]}")
    path = ROOT / "benchmarks" / "results" / "damping_order.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
