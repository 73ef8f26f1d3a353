"""The coupler's blow-up detection: each symptom of a failing window is caught, and the
motion of an eroding plate is not mistaken for one."""

from __future__ import annotations

import numpy as np
import pytest

from coupler.coupling.checks import window_problem
from coupler.exchange.protocol import Forces, State

N = 6
DX = 1e-3  # m
M = 2.0  # horizon ratio


def state(positions, damage=None, eroded=None) -> State:
    n = len(positions)
    return State(0.0, 1, np.asarray(positions, float), np.zeros((n, 3)),
                 np.zeros(n) if damage is None else np.asarray(damage, float),
                 np.zeros(n, bool) if eroded is None else np.asarray(eroded, bool),
                 np.zeros((0, 2), int), np.zeros((0, 3)))


def forces(residual=1e-3, f=None, steps=10, duration=0.05) -> Forces:
    return Forces(steps, 1.0, duration, np.zeros(3), residual,
                  np.zeros((N, 3)) if f is None else f)


REST = np.zeros((N, 3))


def test_a_quiet_window_passes():
    moved = REST.copy()
    moved[:, 0] = 0.1 * DX
    assert window_problem(forces(), state(moved), state(REST), DX, M, 0.005) is None


def test_non_finite_forces_are_caught():
    f = np.zeros((N, 3))
    f[2, 1] = np.nan
    assert "non-finite" in window_problem(forces(f=f), state(REST), state(REST), DX, M, None)


def test_markers_outrunning_the_flow_are_caught():
    assert "cannot follow" in window_problem(forces(residual=2.2), state(REST), state(REST),
                                             DX, M, None)


def test_an_intact_particle_jumping_past_the_horizon_is_caught_a_torn_one_is_not():
    moved = REST.copy()
    moved[3, 2] = 2.5 * DX  # more than the horizon m dx = 2 dx
    assert "moved 2.5 dx" in window_problem(forces(), state(moved), state(REST), DX, M, None)
    damage = np.zeros(N)
    damage[3] = 0.9  # torn away by the flow: physical
    assert window_problem(forces(), state(moved, damage), state(REST), DX, M, None) is None


def test_a_collapsing_fluid_step_is_caught():
    # previous windows: dt = 5e-3; now 10 steps in 4e-5 T0: dt = 4e-6 < 1e-3 x 5e-3
    problem = window_problem(forces(duration=4e-5), state(REST), state(REST), DX, M, 5e-3)
    assert "collapsed" in problem


def _plate(name: str):
    import tomllib
    from pathlib import Path

    from coupler.coupling.plate import plate_from_scene
    from coupler.scene import scene_from_dict

    path = Path(__file__).resolve().parent.parent / "workflows" / "scenes" / name
    return plate_from_scene(scene_from_dict(tomllib.loads(path.read_text()), source=path))


@pytest.mark.parametrize("scene", ["channel_erosion_reduced.toml", "coupled_laminar_shear.toml"])
def test_a_column_eroded_down_to_the_anchors_is_found(scene):
    plate = _plate(scene)
    body = plate.body
    shape = body.shape if not plate.plane_strain else body.shape[:2]
    columns = int(np.prod(shape[:-1]))
    eroded = np.zeros(body.n_particles, bool)
    assert len(plate.eroded_through(eroded)) == 0
    # erode every free particle of one column but the deepest: not through yet
    lattice = np.arange(body.n_particles).reshape(shape)
    column = lattice.reshape(columns, shape[-1])[columns // 3]
    free = column[~body.anchored[column]]
    top = plate.exposed_particles(eroded)
    np.testing.assert_array_equal(top, lattice.reshape(columns, shape[-1])[:, -1])
    eroded[free[1:]] = True
    assert len(plate.eroded_through(eroded)) == 0
    assert plate.exposed_particles(eroded)[columns // 3] == free[0]  # the deepest is exposed
    eroded[free[0]] = True
    np.testing.assert_array_equal(plate.eroded_through(eroded), [columns // 3])
    exposed = plate.exposed_particles(eroded)
    assert exposed[columns // 3] == -1
    np.testing.assert_array_equal(np.delete(exposed, columns // 3),
                                  np.delete(top, columns // 3))
