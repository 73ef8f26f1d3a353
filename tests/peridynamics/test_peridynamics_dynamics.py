"""Time integration: conservation, restart equivalence, the critical step and its detection."""

import math

import numpy as np
import pytest

from peridynamics.body import Body
from peridynamics.cases import measure_stability_limit, thesis_material
from peridynamics.output import load_state, save_state
from peridynamics.solid import InstabilityError, Solid


def _periodic(shape, mat):
    return Body.box(shape, mat.spacing, periodic=(True, True, True))


@pytest.mark.parametrize("integrator", ["verlet", "rk3"])
def test_linear_momentum_is_conserved_to_round_off(integrator):
    mat = thesis_material(2)
    body = _periodic((6, 6, 6), mat)
    solid = Solid(body, mat, integrator=integrator)
    solid = Solid(body, mat, integrator=integrator, time_step=0.5 * solid.critical_time_step)
    rng = np.random.default_rng(1)
    v = 1e-3 * mat.wave_speed * rng.standard_normal((body.n_particles, 3))
    v += 0.1 * mat.wave_speed  # a net drift as well
    solid.set_state(velocity=v)
    p0 = solid.momentum()
    scale = (mat.density * solid.volume[:, None] * np.abs(v)).sum()
    for _ in range(1000):
        solid.step()
    # round-off: 1000 steps of sums of ~1e4 terms, each to 1e-16 of the momentum scale
    assert np.abs(solid.momentum() - p0).max() < 1e-12 * scale


def test_total_energy_is_conserved_over_1000_steps_at_half_the_stable_step():
    """A long longitudinal wave in a periodic bar, velocity-Verlet, no damping, no load.

    Verlet conserves a shadow energy; the measured energy oscillates by (omega dt / 2)^2 of
    the kinetic part: 5e-4 for this wave (96 dx long) at half the critical step, with no drift
    (a 48 dx wave gives 2e-3, as (omega dt / 2)^2 predicts).
    """
    mat = thesis_material(2)
    body = _periodic((96, 5, 5), mat)
    probe = Solid(body, mat)
    solid = Solid(body, mat, time_step=0.5 * probe.critical_time_step)
    x = solid.reference_positions[:, 0]
    length = 96 * mat.spacing
    u = np.zeros((body.n_particles, 3))
    u[:, 0] = 1e-4 * length / (2 * math.pi) * np.sin(2 * math.pi * x / length)  # strain 1e-4
    solid.set_state(displacement=u)
    e0 = solid.initial_energy
    worst = 0.0
    for _ in range(1000):
        solid.step()
        worst = max(worst, abs(solid.kinetic_energy() + solid.strain_energy - e0) / e0)
    assert solid.kinetic_energy() > 0.1 * e0  # the wave did move
    assert worst < 1e-3  # the 0.1 %
    assert solid.bonds.intact.all()


@pytest.mark.parametrize("integrator", ["verlet", "rk3"])
def test_restart_from_hdf5_reproduces_the_uninterrupted_run_exactly(integrator, tmp_path):
    mat = thesis_material(2)
    body = Body.box((6, 6, 10), mat.spacing, periodic=(True, True, False), anchored_layers=2)

    def make():
        s = Solid(body, mat, integrator=integrator, damping=1000.0)
        loads = np.zeros((body.n_particles, 3))
        loads[body.layer(-1)] = (4.0 / mat.spacing, 0.0, -1.0 / mat.spacing)  # breaks bonds
        s.set_loads(loads)
        return s

    a = make()
    for _ in range(60):
        a.step()
    save_state(a, tmp_path / "state.h5")
    a.advance(60 * a.time_step)
    b = load_state(tmp_path / "state.h5")
    b.advance(60 * b.time_step)
    assert a.bonds_broken > 0  # the restart carries bond states too
    for name in ("displacement", "velocity", "acceleration", "damage", "eroded"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.bonds.bond, b.bonds.bond)
    assert (a.time, a.step_count) == (b.time, b.step_count)


def test_step_above_the_critical_step_is_refused_with_both_numbers():
    mat = thesis_material(2)
    body = _periodic((6, 6, 6), mat)
    crit = Solid(body, mat).critical_time_step
    with pytest.raises(ValueError) as err:
        Solid(body, mat, time_step=1.2 * crit)
    msg = str(err.value)
    assert f"{1.2 * crit:.6g}" in msg and f"{crit:.6g}" in msg and "force_time_step" in msg


@pytest.mark.parametrize("integrator", ["verlet", "rk3"])
def test_forced_unstable_step_stops_with_a_message_naming_the_limit(integrator):
    mat = thesis_material(2)
    body = _periodic((6, 6, 6), mat)
    crit = Solid(body, mat, integrator=integrator).critical_time_step
    solid = Solid(body, mat, integrator=integrator, time_step=1.3 * crit, force_time_step=True)
    rng = np.random.default_rng(2)
    solid.set_state(velocity=1e-6 * rng.standard_normal((body.n_particles, 3)))
    with pytest.raises(InstabilityError, match=f"critical step {crit:.6g} s"):
        for _ in range(2000):
            solid.step()


@pytest.mark.parametrize("integrator, m", [("verlet", 2), ("verlet", 3), ("rk3", 2), ("rk3", 3)])
def test_measured_stability_limit_matches_the_computed_bound(integrator, m):
    """Bisection on a periodic 8^3 block (its wave numbers include the zone corner).

    Measured / computed: Verlet 1.000 (m = 2), 1.004 (m = 3); RK3 1.005, 1.011 (RK3 damps
    slightly near its limit, so growth by 100 in 1000 steps needs a step a little above it).
    Thesis dt_max = dx / sqrt(E/rho_s) in units of the measured limit: 0.81 (Verlet, m = 2).
    """
    mat = thesis_material(m)
    limit, crit = measure_stability_limit(mat, integrator, steps=600, iterations=8)
    # the computed bound is rigorous for the lattice: the measured limit is not below it
    # (bisection resolution 0.45/2^8 = 0.2 %) and exceeds it by RK3's slow growth only
    assert crit * 0.998 <= limit <= crit * 1.02
    default = Solid(_periodic((8, 8, 8), mat), mat, integrator=integrator).time_step
    assert default < limit
    # the thesis's estimate against the real limit: above the Silling-Askari-type figure
    # (0.6-0.9), below the real limit for Verlet and RK3 at m = 2 and 3
    assert mat.thesis_time_step() < limit
