"""``erosim bench``: speed against accuracy, stability maps and scaling, as JSON and PNG.

One module per chart family: :mod:`.fluid` (resolution, multidirect iterations, Courant map,
cells, MPI), :mod:`.coupling` (window length and scheme, density ratio), :mod:`.solid`
(integrator and step fraction, horizon ratio, step and damping maps, particles), :mod:`.cost`
(a coupled fluid step against a bare one, and the split of a coupled window);
:mod:`.analysis` holds the Pareto front, the power-law fit and the outcome classes,
:mod:`.charts` the figures, :mod:`.report` the JSON, the scaling chart and the summary.
"""

from __future__ import annotations

import functools
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from .analysis import fit_power_law, pareto_front, recommend, run_outcome

__all__ = ["PARTS", "fit_power_law", "pareto_front", "recommend", "run_bench", "run_outcome"]


def _parts(channel_record: Path | None = None
           ) -> list[tuple[str, Callable[..., dict[str, Any]], bool]]:
    """(name, function, needs a work folder) in the order they run."""
    from . import cost, coupling, fluid, solid

    return [
        ("resolution", functools.partial(fluid.resolution, channel_record=channel_record), True),
        ("multidirect", fluid.multidirect, True),
        ("window", coupling.window_length, True),
        ("solid_step", solid.solid_step, False),
        ("horizon", solid.horizon_ratio, False),
        ("stability_solid_step", solid.solid_step_map, False),
        ("stability_damping", solid.solid_damping_map, False),
        ("stability_courant", fluid.courant_map, True),
        ("stability_density", coupling.density_ratio, True),
        ("scaling_cells", fluid.cell_scaling, True),
        ("scaling_particles", solid.particle_scaling, False),
        ("scaling_mpi", fluid.mpi_ranks, True),
        ("cost", cost.cost, True),
    ]


PARTS = ("resolution", "multidirect", "window", "solid_step", "horizon", "stability_solid_step",
         "stability_damping", "stability_courant", "stability_density", "scaling_cells",
         "scaling_particles", "scaling_mpi", "cost")


def run_bench(output: Path, quick: bool = False, parts: list[str] | None = None,
              work: Path | None = None, stream: TextIO = sys.stdout,
              channel_record: Path | None = None) -> dict[str, Any]:
    """Run the benchmark parts, write ``bench.json``, the PNGs and ``summary.md`` in ``output``.

    ``work`` holds the cases (a temporary folder, removed at the end, by default);
    ``channel_record``: the turbulent rigid channel's record (``benchmarks/bench_channel.py``'s
    JSON), drawn as one point beside the resolution part's laminar ones.
    """
    from .report import write_outputs

    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    keep = work is not None
    work = Path(work) if work else Path(tempfile.mkdtemp(prefix="erosim-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    chosen = [p for p in _parts(channel_record) if parts is None or p[0] in parts]
    unknown = set(parts or []) - set(PARTS)
    if unknown:
        raise ValueError(f"--parts: unknown {sorted(unknown)}; expected some of {PARTS}")
    wall0 = time.perf_counter()

    def say(text: str) -> None:
        print(f"[bench {_clock(time.perf_counter() - wall0)}] {text}", file=stream, flush=True)

    results: dict[str, Any] = {}
    timings: dict[str, float] = {}
    try:
        for k, (name, func, needs_work) in enumerate(chosen, 1):
            say(f"part {k}/{len(chosen)}: {name}")
            t0 = time.perf_counter()
            args = (output, quick, say) + ((work / name,) if needs_work else ())
            if needs_work:
                (work / name).mkdir(parents=True, exist_ok=True)
            results[name] = func(*args)
            timings[name] = time.perf_counter() - t0
            say(f"part {name} done in {timings[name]:.1f} s")
            if needs_work and not keep:
                shutil.rmtree(work / name, ignore_errors=True)
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    total = time.perf_counter() - wall0
    command = " ".join(["erosim bench", *(["--quick"] if quick else []),
                        *(["--parts", ",".join(parts)] if parts else []),
                        *(["--channel-record", str(channel_record)] if channel_record else []),
                        "-o", str(output)])
    meta = {"command": command, "quick": quick, "total_wall_s": total, "part_wall_s": timings,
            "cores": os.cpu_count(), "load_average_at_end": list(os.getloadavg()),
            "date": time.strftime("%Y-%m-%d %H:%M"),
            "cost_unit": "core-seconds per unit simulated time (T0 = L0/U0 for the fluid and "
                         "coupled runs, s for the solid); cores = MPI ranks of the fluid, 2 for "
                         "coupled runs (fluid rank + solid process), 1 for the solid"}
    written = write_outputs(output, results, meta)
    say(f"wrote {len(written)} files to {output}")
    say(f"total time {_clock(total)} ({total:.0f} s)")
    return {"meta": meta, "results": results}


def _clock(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 60}:{s % 60:02d}"
