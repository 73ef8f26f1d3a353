"""A run's mean pressure gradient G kept as a small file: long runs in pieces across sessions.

A reference run through G needs several hundred T0 (:mod:`coupler.immersed_wall.gradient`),
longer than one sitting, and a run's folder (its logs, 20 MB per written time) is not kept
from one machine to the next. :func:`keep_piece` writes what the statistics need and what a
continuation starts from, a few hundred kB and one state:

- ``NAME.npz``: G on an even sampling of :data:`SAMPLE` T0 (``t``, ``g``), joined after the
  pieces kept before it, with a ``meta`` record (the scene, its values as its first case
  recorded them, the fluid height, each piece's span, command and cost);
- ``NAME_state.npz``: the flow at the piece's latest written time
  (:func:`coupler.foam.flow_state.save_state`), the next piece's ``[flow] initial_state``.

:func:`load_piece` reads the series back; :func:`coupler.immersed_wall.gradient.gradient_statistics`
takes a kept series wherever it takes a run. The next piece starts at t = 0 from the kept
state, and its times are shifted to follow the kept series' end: the flow carries on from
that state, so no spin-up is dropped at the seam; a piece's series ends at its kept state
(the steps a run made after its latest written time are left to the next piece).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coupler.channel.errors import StatsError
from coupler.channel.geometry import fluid_height
from coupler.foam.records import pressure_gradient_series
from coupler.foam.times import time_directories

__all__ = ["SAMPLE", "keep_piece", "load_piece", "sampled_gradient", "state_path"]

#: the sampling of a kept series [T0]: G's integral time is several T0
SAMPLE = 0.05


def sampled_gradient(case: str | Path, sample: float = SAMPLE) -> tuple[np.ndarray, np.ndarray]:
    """G of a run from its solver logs on an even sampling of ``sample`` from its first step.

    Raises
    ------
    StatsError
        When the logs hold fewer than 2 steps with a pressure gradient.
    """
    t, g = pressure_gradient_series(case)
    if t.size < 2:
        raise StatsError(f"{case}: fewer than 2 solver steps with a pressure gradient in its "
                         "logs: run it first")
    grid = np.arange(t[0], t[-1] + 1e-12, sample)
    return grid, np.interp(grid, t, g)


def state_path(series: str | Path) -> Path:
    """The state kept beside the series ``series`` (``NAME_state.npz``)."""
    series = Path(series)
    return series.with_name(series.stem + "_state.npz")


def load_piece(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(t, g, meta) of a series written by :func:`keep_piece`."""
    with np.load(path) as data:
        return data["t"], data["g"], json.loads(str(data["meta"]))


def keep_piece(case: str | Path, out: str | Path, run: dict, after: str | Path | None = None,
               sample: float = SAMPLE) -> dict:
    """Keep the run ``case`` as ``out`` (its sampled G) and ``out``'s state (its latest written
    time); ``run``: what the piece's record says of the run (its command, ranks, cost, ...).
    ``after``: a kept series this run continues (it started from that series' state): its
    times are shifted to follow that series' end, and the two are joined. Returns the meta.

    Raises
    ------
    StatsError
        Without a written time to keep, or when ``after`` holds a fluid of another height.
    """
    from coupler.foam.flow_state import save_state

    case, out = Path(case), Path(out)
    written = time_directories(case)
    if not written or written[-1][0] <= 0:
        raise StatsError(f"{case}: no written time after the start to keep as its state")
    t, g = sampled_gradient(case, sample)
    # the series ends at the kept state, where the next piece starts
    upto = t <= written[-1][0] + 1e-9
    t, g = t[upto], g[upto]
    height = fluid_height(case)
    pieces = []
    if after is not None:
        t0, g0, meta0 = load_piece(after)
        if not np.isclose(meta0["fluid_height"], height, rtol=1e-9):
            raise StatsError(f"{case} holds a fluid {height:g} high, {after} "
                             f"{meta0['fluid_height']:g}: a piece continues its own run")
        # this run started at t = 0 from the state kept at the series' end
        shift = meta0["state_time"]
        later = t + shift > t0[-1] + 1e-9
        t, g = np.concatenate([t0, t[later] + shift]), np.concatenate([g0, g[later]])
        pieces = meta0["pieces"]
    else:
        shift = 0.0
    span = [float(t[0]) if not pieces else pieces[-1]["span"][1], float(t[-1])]
    pieces = pieces + [{**run, "span": span, "shift": float(shift)}]
    meta = {"fluid_height": height, "sample": sample, "pieces": pieces,
            "scene": pieces[0].get("scene"),
            # the scene as the first piece's case recorded it: the next piece's, from the state
            "scene_values": (meta0["scene_values"] if after is not None else
                             json.loads((case / "erosim_case.json").read_text())["scene"])}
    out.parent.mkdir(parents=True, exist_ok=True)
    save_state(case, written[-1][1].name, state_path(out))
    meta["state_time"] = float(written[-1][0]) + shift
    np.savez_compressed(out, t=t, g=g, meta=json.dumps(meta))
    return meta
