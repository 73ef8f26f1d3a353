"""The solid's own instability check with damping: a damped step above its bound, where the
damping work and the kinetic energy blow up together, is stopped with a message that says what
to change; a damped run below the blow-up is not, even where its bookkept damping work comes out
positive."""

from __future__ import annotations

import numpy as np
import pytest

from peridynamics.body import Body
from peridynamics.cases import thesis_material
from peridynamics.solid import InstabilityError, Solid

# the block of the bench's damping map (coupler/bench/solid.py): periodic 12 x 12, plane strain
MAT = thesis_material(2.0, "plane_strain", "lattice")
BODY = Body.box((12, 12), MAT.spacing, periodic=(True, True, False))
UNDAMPED_BOUND = Solid(BODY, MAT).critical_time_step


def _block(ratio: float, damping: float) -> Solid:
    """Verlet at ``ratio`` x the undamped bound (forced), from seeded random velocities."""
    solid = Solid(BODY, MAT, time_step=ratio * UNDAMPED_BOUND, force_time_step=True,
                  damping=damping, threads=1)
    rng = np.random.default_rng(0)
    v0 = 1e-9 * MAT.wave_speed * rng.standard_normal((BODY.n_particles, 3))
    v0[:, 2] = 0.0
    solid.set_state(velocity=v0)
    return solid


@pytest.mark.parametrize("ratio, damping", [(0.5, 1e6), (0.9, 3e5), (0.5, 3e6)])
def test_a_damped_step_above_its_bound_is_stopped_before_the_body_disintegrates(ratio, damping):
    # the damping map's failures the checks missed: 0.5 x the undamped bound with c = 1e6 (energy grew
    # 2e15x) and 0.9 x with 3e5 (1.5e12x), and 0.5 x with 3e6, read "stable" because every
    # bond had broken and the detached body had no energy left
    solid = _block(ratio, damping)
    assert solid.time_step > solid.critical_time_step  # beyond the damped bound
    with pytest.raises(InstabilityError) as err:
        for _ in range(500):
            solid.step()
    assert solid.bonds_broken == 0  # stopped before the blow-up tore the lattice
    message = str(err.value)
    assert f"critical step {solid.critical_time_step:.6g} s" in message
    assert "damping rate" in message and "reduce time_step" in message
    assert "lower damping" in message


def test_damping_work_that_comes_out_positive_in_a_stable_run_does_not_stop_it():
    # 0.9 x the undamped bound with c = 1e5 is above the computed damped bound (0.876) but
    # stable: the energy decays 250x in 500 steps. The bookkept damping work (force at the
    # half-step velocity times the next increment) of its fastest modes comes out positive,
    # +1.6 x the initial energy: within the estimator's error, below the 10x limit.
    solid = _block(0.9, 1e5)
    e0 = solid.initial_energy
    for _ in range(500):
        solid.step()
    assert solid.damping_work > 0.0
    assert solid.kinetic_energy() + solid.strain_energy < 0.01 * e0


def test_an_undamped_forced_step_names_the_undamped_bound_only():
    solid = _block(1.5, 0.0)
    with pytest.raises(InstabilityError) as err:
        for _ in range(100):
            solid.step()
    message = str(err.value)
    assert "2/omega_max" in message and "reduce time_step (or safety_factor)" in message
    assert "damping rate" not in message
