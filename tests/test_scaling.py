"""Unit conversions (coupler.scaling) and the history's clock and named columns."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from coupler.coupling.history import (
    BROKEN_BOND,
    DETACHMENT,
    TIMING,
    History,
    coupling_start_time,
    time_since_coupling,
)
from coupler.scaling import Scaling, load_to_stress, similar_material, similarity_groups

# Round-off: a few float64 operations on numbers of order one.
ROUND_OFF = 1e-14

THESIS = Scaling(length=0.1, velocity=0.5, fluid_density=1000.0)


def test_thesis_scales():
    assert THESIS.time == pytest.approx(0.2, rel=ROUND_OFF)
    assert THESIS.stress == pytest.approx(250.0, rel=ROUND_OFF)  # rho_f U0^2
    assert THESIS.force_density == pytest.approx(2500.0, rel=ROUND_OFF)  # rho_f U0^2 / L0
    assert THESIS.inertial_stress(1200.0) == pytest.approx(300.0, rel=ROUND_OFF)


def test_conversions_go_there_and_back():
    x = np.array([0.25, 1.0, 3.5])
    np.testing.assert_allclose(THESIS.position_to_fluid(THESIS.position_to_solid(x)), x,
                               rtol=ROUND_OFF)
    assert float(THESIS.time_to_fluid(THESIS.time_to_solid(7.0))) == pytest.approx(7.0,
                                                                                rel=ROUND_OFF)
    assert float(THESIS.velocity_to_fluid(0.25)) == pytest.approx(0.5, rel=ROUND_OFF)
    assert float(THESIS.volume_to_fluid(1e-3)) == pytest.approx(1.0, rel=ROUND_OFF)
    # a non-dimensional force of 1 is rho_f U0^2 L0^2 = 2.5 N
    np.testing.assert_allclose(THESIS.force_to_newton(np.array([1.0, 0.0, -2.0])),
                               [2.5, 0.0, -5.0], rtol=ROUND_OFF)


def test_marker_load_and_interface_stress_balance_the_marker_force():
    # b = f* F / dV; b times the particle volume dx^3 is the force in newtons, and b dx over
    # the face dx^2 is that force per face area (5.7)
    dx = 0.125
    force = np.array([[0.002, 0.0, -0.001]])
    b = THESIS.load_to_solid(force, np.array([dx**3]))
    spacing = float(THESIS.position_to_solid(dx))
    np.testing.assert_allclose(b * spacing**3, THESIS.force_to_newton(force), rtol=ROUND_OFF)
    np.testing.assert_allclose(load_to_stress(b, spacing) * spacing**2,
                               THESIS.force_to_newton(force), rtol=ROUND_OFF)


def test_scaling_from_history_attrs_falls_back_on_the_scene():
    attrs = {"L0": 0.1, "U0": 0.5, "rho_f": 1000.0, "T0": 0.2, "dx": 0.01}
    assert Scaling.from_history_attrs(attrs) == THESIS
    old = {"scene": json.dumps({"units": {"length": 0.1, "velocity": 0.5,
                                          "fluid_density": 1000.0}})}
    assert Scaling.from_history_attrs(old) == THESIS
    units = {"length": 0.2, "velocity": 1.0, "fluid_density": 998.0}
    assert Scaling.from_history_attrs({}, units) == Scaling.from_units(units)
    with pytest.raises(ValueError, match="velocity"):
        Scaling.from_units({**units, "velocity": 0.0})


def test_a_similar_material_keeps_every_group():
    solid = {"youngs_modulus": 50.0, "solid_density": 1200.0, "fracture_energy": 132.1,
             "damping": 1000.0}
    new = similar_material(solid["youngs_modulus"], solid["solid_density"],
                           solid["fracture_energy"], solid["damping"], 0.5, 2.0,
                           background_damping=10.0)
    before = similarity_groups(4500.0, solid["youngs_modulus"], solid["solid_density"], 0.5,
                               1000.0, 0.1, solid["fracture_energy"], solid["damping"])
    after = similarity_groups(4500.0, new["youngs_modulus"], new["density"], new["velocity"],
                              1000.0, 0.1, new["fracture_energy"], new["damping"])
    for name, value in before.items():
        assert after[name] == pytest.approx(value, rel=ROUND_OFF), name
    assert new["background_damping"] == pytest.approx(40.0, rel=ROUND_OFF)  # like c


# ------------------------------------------------------------------- the history's clock

def _history(path, coupled: list[int], time_s: list[float], duration: float = 0.5) -> None:
    static = {"arrays": {"reference_positions": (np.zeros((2, 3)), "m", ""),
                         "anchored": (np.zeros(2, bool), "", ""),
                         "surface": (np.arange(1), "", "")},
              "attrs": {"L0": 0.1, "U0": 0.5, "rho_f": 1000.0, "T0": 0.2, "dx": 0.05},
              "n_surface": 1, "n_particles": 2}
    history = History(path, static)
    for w, (c, t) in enumerate(zip(coupled, time_s, strict=True)):
        det = np.array([[w, 0.0, 1, 0.1, 0.2, 0.3, 4.0, 5.0, 6.0]]) if w == len(coupled) - 1 \
            else np.zeros((0, 9))
        history.append({"index": w, "time": t / 0.2, "time_s": t, "duration": duration,
                        "steps": 5, "coupled": c, "force": np.zeros(3), "force_n": np.zeros(3),
                        "solid_load_n": np.zeros(3), "eroded": 0, "bonds_broken": w,
                        "residual": 0.0, "timing": np.array([1.0, 2.0, 3.0, 4.0])},
                       np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(2),
                       np.array([[w, 0, 1, 0.0, 0.0, 0.05]]), det)
    history.close()


def test_time_since_coupling_counts_from_the_end_of_the_spin_up(tmp_path):
    _history(tmp_path / "h.h5", [0, 0, 1, 1], [0.1, 0.2, 0.3, 0.4])
    with h5py.File(tmp_path / "h.h5", "r") as h:
        assert coupling_start_time(h) == 0.2
        np.testing.assert_allclose(time_since_coupling(h), [-0.1, 0.0, 0.1, 0.2],
                                   atol=ROUND_OFF)
        # a history still being written: its first rows only
        assert coupling_start_time(h, windows=2) == 0.2  # all spin-up: the last window's end


def test_a_run_coupled_from_its_first_window_counts_from_that_window_s_start(tmp_path):
    # duration 0.5 T0 = 0.1 s: the first window started at 1.0 - 0.1 s
    _history(tmp_path / "h.h5", [1, 1], [1.0, 1.1])
    with h5py.File(tmp_path / "h.h5", "r") as h:
        assert coupling_start_time(h) == pytest.approx(0.9, rel=ROUND_OFF)
        np.testing.assert_allclose(time_since_coupling(h), [0.1, 0.2], rtol=1e-12)


def test_history_tables_name_their_columns(tmp_path):
    _history(tmp_path / "h.h5", [0, 1, 1], [0.1, 0.2, 0.3])
    with h5py.File(tmp_path / "h.h5", "r") as h:
        assert list(h["detachments"].attrs["columns"]) == [
            "window", "time_s", "particle", "x", "y", "z", "bx", "by", "bz"]
        assert list(h["broken_bonds"].attrs["columns"]) == ["window", "i", "j", "x", "y", "z"]
        assert list(h["windows/timing"].attrs["columns"]) == list(TIMING._fields)
        row = h["detachments"][0]
        assert row[DETACHMENT.window] == 2 and row[DETACHMENT.particle] == 1
        np.testing.assert_array_equal(row[DETACHMENT.position], [0.1, 0.2, 0.3])
        np.testing.assert_array_equal(row[DETACHMENT.load], [4.0, 5.0, 6.0])
        np.testing.assert_array_equal(h["broken_bonds"][:, BROKEN_BOND.window], [0, 1, 2])
        assert h["windows/timing"][0, TIMING.coupler] == 4.0
    # a restart truncates the row tables by their window column
    History(tmp_path / "h.h5", truncate_to=2).close()
    with h5py.File(tmp_path / "h.h5", "r") as h:
        np.testing.assert_array_equal(h["broken_bonds"][:, BROKEN_BOND.window], [0, 1])
        assert h["detachments"].shape[0] == 0


def test_the_coupler_time_of_writing_a_row_lands_in_that_row(tmp_path):
    # the coupler's part of a window includes writing the window's own row, known only after
    _history(tmp_path / "h.h5", [0, 1, 1], [0.1, 0.2, 0.3])
    history = History(tmp_path / "h.h5")
    history.add_to_last_timing(TIMING.coupler, 0.25)
    history.close()
    with h5py.File(tmp_path / "h.h5", "r") as h:
        np.testing.assert_array_equal(h["windows/timing"][:, TIMING.coupler], [4.0, 4.0, 4.25])
        np.testing.assert_array_equal(h["windows/timing"][:, TIMING.fluid], [1.0, 1.0, 1.0])
