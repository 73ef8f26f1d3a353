"""A run's G kept in pieces (coupler.immersed_wall.series), with the real pimpleFoam: a laminar
channel run once to t = 4 and again in two pieces, the second from the state the first kept."""

from __future__ import annotations

import numpy as np
import pytest

from coupler.channel.errors import StatsError
from coupler.foam.case import write_case
from coupler.foam.run import run_case
from coupler.immersed_wall.gradient import gradient_statistics
from coupler.immersed_wall.series import keep_piece, load_piece, sampled_gradient, state_path
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam

RUN = {"command": "test", "ranks": 1, "cpu_s": 1.0, "wall_s": 1.0}


def plug_flow(name: str, end: float, state: str | None = None) -> dict:
    # a plug (u = 1) between two walls at Re 20 relaxes to the parabola: G falls by a factor of
    # several over the viscous time h^2 / (pi^2 nu) = 2, so the series has a shape to match
    flow = ({"initial": "state", "initial_state": state} if state
            else {"initial": "uniform"})
    return {"scene": {"name": name},
            "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.0, "nx": 4, "ny": 2, "nz": 16},
            "flow": {"reynolds_bulk": 20.0, **flow},
            "time": {"end_time": end, "max_courant": 0.9, "max_dt": 0.02,
                     "write_interval": 1.0, "purge_write": 0}}


def test_a_run_in_two_pieces_is_the_run_in_one(tmp_path):
    whole = tmp_path / "whole"
    write_case(scene_from_dict(plug_flow("whole", 4.0)), whole)
    run_case(whole, stream=None)
    first = tmp_path / "first"
    write_case(scene_from_dict(plug_flow("first", 2.0)), first)
    run_case(first, stream=None)
    series = tmp_path / "kept" / "plug.npz"
    meta = keep_piece(first, series, {**RUN, "scene": "plug"})
    assert meta["state_time"] == pytest.approx(2.0) and meta["fluid_height"] == pytest.approx(1.0)
    assert state_path(series).is_file() and len(meta["pieces"]) == 1
    second = tmp_path / "second"
    write_case(scene_from_dict(plug_flow("second", 2.0, str(state_path(series)))), second)
    run_case(second, stream=None)
    meta = keep_piece(second, series, {**RUN, "scene": "plug"}, after=series)
    t, g, kept = load_piece(series)
    assert kept == meta and [p["shift"] for p in meta["pieces"]] == [0.0, 2.0]
    assert meta["state_time"] == pytest.approx(4.0)
    # one sampling across the seam, and the joined series is the uninterrupted run's: the
    # second piece starts from the first's velocity and pressure, stored as float32 (a
    # relative error of 6e-8) and takes its own time steps after the seam (1.2e-6 measured)
    assert np.diff(t).max() < 0.05 + 0.03 and np.all(np.diff(t) > 0)
    tw, gw = sampled_gradient(whole)
    ref = np.interp(t, tw, gw)
    late = t > 0.5  # the first steps of a plug, where G changes by its own size per step
    assert g[0] / g[-1] > 2  # the series has a shape: G falls to the parabola's
    assert np.max(np.abs(g[late] / ref[late] - 1)) < 1e-5
    # a kept series gives the statistics the run's logs give
    a, b = gradient_statistics(series, 3.0), gradient_statistics(whole, 3.0)
    assert a["mean"] == pytest.approx(b["mean"], rel=1e-4)
    assert a["fluid_height"] == b["fluid_height"]
    taller = tmp_path / "taller"
    write_case(scene_from_dict({**plug_flow("taller", 1.0),
                                "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.25, "nx": 4,
                                           "ny": 2, "nz": 20}}), taller)
    run_case(taller, stream=None)
    with pytest.raises(StatsError, match="a piece continues its own run"):
        keep_piece(taller, tmp_path / "other.npz", RUN, after=series)
