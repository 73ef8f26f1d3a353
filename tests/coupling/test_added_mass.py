"""The added-mass correction of the explicit coupling: the solid's per-particle inertia, its
frame on the wire, and the correction's effect on the lagged exchange."""

from __future__ import annotations

import numpy as np
import pytest

from coupler.coupling.loads import added_mass_correction
from coupler.exchange.protocol import Loads, ProtocolError
from peridynamics.body import Body
from peridynamics.material import PMBMaterial
from peridynamics.solid import Solid

RHO_S = 5000.0
DX = 1e-3


def periodic_block(**kw) -> Solid:
    material = PMBMaterial(youngs_modulus=1e4, density=RHO_S, fracture_energy=1.0, spacing=DX,
                           horizon_ratio=2.0)
    body = Body.box((6, 6, 6), DX, periodic=(True, True, True))
    return Solid(body, material, **kw)


def test_added_density_is_inertia_under_a_uniform_load():
    # A periodic block under a uniform load translates rigidly (no bond stretches): after T the
    # velocity is b T / (rho_s + rho_a) exactly for velocity-Verlet, whatever rho_a.
    solid = periodic_block()
    rho_a = 3000.0
    solid.set_added_density(rho_a)
    b = np.array([2.0e3, -1.0e3, 5.0e2])
    solid.set_loads(np.tile(b, (solid.n_particles, 1)))
    n = solid.advance(50 * solid.time_step)
    expected = b * solid.time / (RHO_S + rho_a)
    np.testing.assert_allclose(solid.velocity, np.tile(expected, (solid.n_particles, 1)),
                               rtol=1e-10)
    assert n == 50
    # the energy balance carries the added inertia: kinetic energy = work of the loads
    ke = 0.5 * (RHO_S + rho_a) * solid.volume.sum() * expected @ expected
    assert solid.kinetic_energy() == pytest.approx(ke, rel=1e-9)
    assert solid.external_work == pytest.approx(ke, rel=1e-6)


def test_changing_the_added_density_does_not_trip_the_energy_check(tmp_path):
    solid = periodic_block(check_interval=1)
    solid.set_loads(np.tile([1e3, 0.0, 0.0], (solid.n_particles, 1)))
    for rho_a in (0.0, 8000.0, 500.0, 0.0, 20000.0):  # exposure changes window by window
        solid.set_added_density(rho_a)
        solid.advance(5 * solid.time_step)  # InstabilityError if the bookkeeping were off
    # restart is bit for bit, the inertia included
    solid.save(tmp_path / "s.h5")
    again = Solid.load(tmp_path / "s.h5")
    np.testing.assert_array_equal(again.inertia, solid.inertia)
    for s in (solid, again):
        s.advance(7 * s.time_step)
    np.testing.assert_array_equal(again.velocity, solid.velocity)
    np.testing.assert_array_equal(again.displacement, solid.displacement)


def test_added_density_is_refused_when_negative():
    solid = periodic_block()
    with pytest.raises(ValueError, match="added_density"):
        solid.set_added_density(-1.0)


def test_loads_frame_carries_the_added_density():
    loads = np.arange(12.0).reshape(4, 3)
    rho_a = np.array([0.0, 4000.0, 4000.0, 0.0])
    back = Loads.decode(Loads(0.25, loads, rho_a).encode())
    np.testing.assert_array_equal(back.loads, loads)
    np.testing.assert_array_equal(back.added_density, rho_a)
    assert Loads.decode(Loads(0.25, loads).encode()).added_density is None
    with pytest.raises(ValueError, match="added_density"):
        Loads(0.25, loads, rho_a[:3]).encode()
    with pytest.raises(ProtocolError):
        Loads.decode(Loads(0.25, loads, rho_a).encode()[:-8])


def lagged_exchange(rho_f_over_rho_s: float, dragged: float, coefficient: float,
                    windows: int = 80, external: float = 0.0) -> np.ndarray:
    """Window-mean accelerations of one particle exchanged explicitly with a fluid model.

    The fluid sees the particle's mean velocity of the last window (``marker_velocity =
    displacement``) and answers, for the window, the reaction of the fluid it drags (``dragged``
    particle volumes of it) when that velocity changed: -rho_f w (v_m - v_m,before) / T. The
    particle then advances the window with that load, an external load, and the correction.
    """
    rho_f, period = rho_f_over_rho_s * RHO_S, 0.01
    v = 0.0
    mean_before, mean_last = 0.0, 1e-3  # a disturbance
    accelerations = []
    for _ in range(windows):
        seen, seen_before = np.array([[mean_last, 0, 0]]), np.array([[mean_before, 0, 0]])
        fluid = -rho_f * dragged * (seen - seen_before) / period
        loads, rho_a = added_mass_correction(fluid + [[external, 0, 0]], np.array([0]),
                                             coefficient * rho_f, seen, seen_before, period)
        a = loads[0, 0] / (RHO_S + rho_a[0])
        mean_before, mean_last = mean_last, v + 0.5 * a * period
        v += a * period
        accelerations.append(a)
    return np.array(accelerations)


def test_plain_explicit_exchange_fails_for_a_light_solid_and_the_correction_holds_it():
    # rho_f w / rho_s = 8 (a solid twice as light as water, an isolated marker's w = 4):
    # without the correction every window amplifies the disturbance (|lambda|^2 = 4);
    # with C_a = 4 it dies out at once.
    plain = np.abs(lagged_exchange(2.0, 4.0, 0.0))
    corrected = np.abs(lagged_exchange(2.0, 4.0, 4.0))
    assert plain[-1] > 1e6 * plain[:5].max()
    assert corrected[-1] < 1e-6 * max(corrected[:5].max(), 1e-30) + 1e-300
    # and the correction keeps the stable range of the heavy solid stable
    assert np.abs(lagged_exchange(0.2, 8.0, 4.0))[-1] < 1e-6


@pytest.mark.parametrize("ratio, dragged, coefficient",
                         [(0.2, 1.0, 0.0), (0.2, 1.0, 4.0), (0.2, 8.0, 4.0), (2.0, 6.0, 4.0),
                          (10.0, 1.0, 4.0)])
def test_the_exchange_reaches_the_true_added_mass_inertia(ratio, dragged, coefficient):
    # Under a constant external load the particle and the fluid it drags accelerate together:
    # a = b / (rho_s + w rho_f), whatever C_a in the stable range (the correction is exact at
    # constant acceleration).
    b = 1.0e3
    a = lagged_exchange(ratio, dragged, coefficient, windows=200, external=b)
    assert a[-1] == pytest.approx(b / (RHO_S * (1.0 + dragged * ratio)), rel=1e-9)
