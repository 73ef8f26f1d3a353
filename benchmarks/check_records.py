"""What the records of the tests' checks share (solid_checks.py, fluid_checks.py,
coupled_checks.py): each check measured in turn, with its wall time and one printed line, and
the machine it ran on."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path


def measure_each(checks: dict[str, tuple[Callable[[], dict], Callable[[dict], str]]]) -> dict:
    """Each check's ``measure()`` in turn, its wall time added as ``wall_s``; prints its
    ``line(result)``. Returns the results by name."""
    results = {}
    for name, (measure, line) in checks.items():
        start = time.perf_counter()
        result = measure()
        result["wall_s"] = time.perf_counter() - start
        results[name] = result
        print(f"{name}: {line(result)} ({result['wall_s']:.1f} s)", flush=True)
    return results


def machine(**extra) -> dict:
    """The machine a record was measured on: its processor, cores and load at the end."""
    return {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(), **extra,
            "load_average_at_end": os.getloadavg()}


def write_record(path: Path, record: dict) -> None:
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {path}")
