"""The damping split from the step (``[solid] damping_scheme = 'split'``).

Each step is half a step of the damping alone, the undamped step, and half a step of the
damping alone; the damping alone is one Runge-Kutta-Legendre step of dv/dt = -c (v - v_avg) /
rho_i (``peridynamics.damping_split.SplitDamping``), stable for any step. The plate: the
thesis's material (E = 50 Pa, rho_s = 5000 kg/m^3) on a 6 x 6 x 14 lattice of the thesis's spacing, periodic in x
and y, 2 anchored layers.
"""

from __future__ import annotations

import numpy as np
import pytest

from peridynamics.body import Body
from peridynamics.cases import (
    DAMPING_PHIC_1000,
    THESIS,
    damping_plate,
    relative_motion_decay,
    thesis_plate_material,
    vibrating,
)
from peridynamics.material import PMBMaterial
from peridynamics.solid import InstabilityError, Solid

DX = THESIS["spacing"]
RHO = THESIS["density"]
THESIS_PHIC_DAMPING = DAMPING_PHIC_1000
material, plate = thesis_plate_material, damping_plate


def test_split_damping_converges_at_second_order_where_the_explicit_step_is_stable():
    # c = 2e4 (rho_s / c = 0.25 s against a period of the shear mode of 0.9 s): the split
    # scheme's error against a 64x finer explicit run falls as dt^2 (measured 2.04 and 2.16
    # over the last two halvings; the explicit scheme's own: 1.70, 1.54, its damping taken at
    # the half-step velocity), and the two schemes agree to their error.
    c, duration = 2e4, 0.4608
    base = 0.9 * plate(0.0, "explicit").critical_time_step
    reference = plate(c, "explicit", base / 64)
    reference.set_state(velocity=vibrating(reference))
    reference.advance(duration)
    scale = np.abs(reference.displacement).max()
    errors, finals = [], {}
    for k in (2, 4, 8):
        for scheme in ("split", "explicit"):
            s = plate(c, scheme, base / k)
            s.set_state(velocity=vibrating(s))
            s.advance(duration)
            finals[scheme] = s.displacement.copy()
            if scheme == "split":
                errors.append(np.abs(s.displacement - reference.displacement).max() / scale)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.8), (errors, orders)
    assert np.abs(finals["split"] - finals["explicit"]).max() / scale < 2 * 5.4e-3


def test_a_long_wave_of_relative_motion_decays_at_its_exact_rate_at_any_step():
    # A wave of 16 spacings (lambda = 0.0715) at c h / rho_s = 5 a step (the explicit step
    # would be 10x shorter): its own rate c lambda / rho_s = 36 / s gives 0.028 over 10 steps.
    # Holding the family means over each half step (the first split of 2026-12-22) capped the
    # decay at 1 - lambda a half step, 0.25 over the same span; the Runge-Kutta-Legendre step
    # moves the means with its stages: within 1.1 %, and second order.
    factor, exact = relative_motion_decay(2.5e6, 0.01, 10)
    assert exact == pytest.approx(0.028, rel=0.02)
    assert factor == pytest.approx(exact, rel=0.011)
    fine, _ = relative_motion_decay(2.5e6, 0.005, 20)
    assert abs(fine - exact) < 0.35 * abs(factor - exact)
    # Phic = 1000 at the undamped step (c h / rho_s = 54): a wave of 80 spacings (the length of
    # the reduced scene's surface wave, 0.83 L0) decays at its rate, 0.204 in 10 steps
    factor, exact = relative_motion_decay(THESIS_PHIC_DAMPING, 0.0108, 10, length=80)
    assert exact == pytest.approx(0.204, rel=0.01)
    assert factor == pytest.approx(exact, rel=0.01)


def test_one_particle_among_anchors_decays_at_the_exact_rate():
    # Its family mean is the anchors' velocity, 0, whatever it does: dv/dt = -(c / rho) v,
    # v = v0 exp(-c t / rho). E = 1e-6 Pa keeps the bonds' force out of it (10 steps of 2 ms).
    c = THESIS_PHIC_DAMPING / 50  # c h / rho = 0.2 a step

    def run(steps: int) -> tuple[Solid, int, np.ndarray]:
        solid = plate(c, "split", dt=0.02 / steps, mat=material(1e-6))
        centre = int(np.argmin(np.abs(solid.reference_positions
                                      - solid.reference_positions.mean(axis=0)).sum(axis=1)))
        solid.anchored[:] = True
        solid.anchored[centre] = False
        solid.free[:] = ~solid.anchored
        v0 = np.zeros((solid.n_particles, 3))
        v0[centre] = [1e-3, -2e-3, 5e-4]
        solid.set_state(velocity=v0)
        solid.advance(0.02)
        return solid, centre, v0

    exact = np.exp(-c / RHO * 0.02)
    solid, centre, v0 = run(10)
    error = np.abs(solid.velocity[centre] / v0[centre] - exact).max()
    assert error < 5e-3 * exact
    fine, _, _ = run(20)
    assert np.abs(fine.velocity[centre] / v0[centre] - exact).max() < 0.3 * error
    # the damping's work is the kinetic energy it took
    ke0 = 0.5 * RHO * solid.volume[centre] * (v0[centre] @ v0[centre])
    assert solid.damping_work == pytest.approx(solid.kinetic_energy() - ke0, rel=1e-9)


def test_the_thesis_damping_number_runs_at_the_undamped_step_and_keeps_the_static_shear():
    # Phic = 1000 (c = 2.5e7 kg/(m^3 s)): the explicit damped step would be 64 x shorter; split,
    # the plate runs at 0.9 x the undamped bound, stays bounded, and comes to rest at the
    # static deflection of the undamped solver (found by dynamic relaxation, c_b = 5e4, near
    # the critical damping of the plate's shear mode),
    # the damping of relative motion leaving equilibria alone.
    explicit = plate(THESIS_PHIC_DAMPING, "explicit")
    split = plate(THESIS_PHIC_DAMPING, "split")
    assert split.critical_time_step > 60 * explicit.critical_time_step
    with pytest.raises(InstabilityError):
        fast = plate(THESIS_PHIC_DAMPING, "explicit", dt=split.time_step)
        fast.set_state(velocity=vibrating(fast))
        fast.advance(40 * split.time_step)
    top = np.isclose(split.reference_positions[:, 2], split.reference_positions[:, 2].max())
    loads = np.zeros((split.n_particles, 3))
    loads[top, 0] = 1.0 / DX  # 1 Pa of shear on the top layer
    relaxed = plate(0.0, "explicit", cb=5e4)
    for s in (split, relaxed):
        s.set_loads(loads)
        s.advance(12.0)  # the overdamped shear mode relaxes at about 1 / s
    static = relaxed.displacement[top, 0].mean()
    assert split.displacement[top, 0].mean() == pytest.approx(static, rel=1e-3)
    assert split.kinetic_energy() < 1e-6 * split.external_work
    # the energy balance holds with the damping's work: nothing tripped the check, and the
    # balance closes to the step's error
    expected = split.initial_energy + split.external_work + split.damping_work
    assert abs(split.kinetic_energy() + split.strain_energy - expected) < \
        1e-2 * split.external_work


@pytest.mark.parametrize("shape, periodic", [((6, 5, 7), (True, True, False)),
                                             ((7, 6, 1), (True, False, False)),
                                             ((5, 6, 6), (False, False, False))])
def test_the_dense_family_sum_is_the_csr_sum_with_broken_bonds_and_images(shape, periodic):
    # The split damping's family sum on a lattice body: the dense sum over every offset less
    # the bonds not intact must be the CSR sum over the intact bonds to round-off (1e-13 of
    # the sum's scale), periodic images and box faces included, and follow the bond states
    # when they change (a first break, then more).
    from peridynamics import kernels as K
    from peridynamics.damping_split import DenseFamilySum

    body = Body.box(shape, DX, periodic=periodic, anchored_layers=0)
    mat = material() if shape[2] > 1 else PMBMaterial(
        youngs_modulus=50.0, density=RHO, fracture_energy=1e3, spacing=DX, horizon_ratio=2.0,
        dimension="plane_stress", thickness=DX)
    solid = Solid(body, mat, damping=1.0, damping_scheme="split", threads=1)
    dense = DenseFamilySum(solid._stencil)
    rng = np.random.default_rng(7)
    v = rng.standard_normal((solid.n_particles, 3))
    b = solid.bonds
    intact = np.ones(b.n_bonds, dtype=bool)
    for fraction in (0.0, 0.05, 0.3):
        intact &= rng.random(b.n_bonds) >= fraction
        solid.set_bond_states(intact)
        csr, got = np.zeros_like(v), np.zeros_like(v)
        K.family_velocity_sum(v, solid.volume, b.indptr, b.partner, b.bond, b.chunk_start,
                              b.beta, csr)
        dense(v, got)
        scale = np.abs(csr).max()
        assert np.abs(got - csr).max() < 1e-13 * scale, fraction
