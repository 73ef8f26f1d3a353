"""The damping split from the step (``[solid] damping_scheme = 'split'``).

Each step is half a step of the damping alone, the undamped step, and half a step of the
damping alone; the damping alone takes v_i - v_avg,i down by exp(-c h / rho_i) with the family
means held (``peridynamics.integrators.relax_damping``). The plate: the thesis's material
(E = 50 Pa, rho_s = 5000 kg/m^3) on a 6 x 6 x 14 lattice of the thesis's spacing, periodic in x
and y, 2 anchored layers.
"""

from __future__ import annotations

import numpy as np
import pytest

from peridynamics.body import Body
from peridynamics.material import PMBMaterial
from peridynamics.solid import InstabilityError, Solid

DX = 1.04e-3
RHO = 5000.0
#: Phic = 1000 (c L0 / (rho_s U0)) of the thesis's scales L0 = 0.1 m, U0 = 0.5 m/s, in SI
THESIS_PHIC_DAMPING = 1000.0 * RHO * 0.5 / 0.1


def material(youngs_modulus: float = 50.0) -> PMBMaterial:
    return PMBMaterial(youngs_modulus=youngs_modulus, density=RHO, fracture_energy=1e3,
                       spacing=DX, horizon_ratio=2.0)


def plate(c: float, scheme: str, dt: float | None = None, cb: float = 0.0,
          mat: PMBMaterial | None = None) -> Solid:
    body = Body.box((6, 6, 14), DX, periodic=(True, True, False), anchored_layers=2)
    return Solid(body, mat or material(), damping=c, background_damping=cb,
                 damping_scheme=scheme, time_step=dt, force_time_step=dt is not None,
                 threads=1)


def vibrating(solid: Solid) -> np.ndarray:
    """A shear mode of the plate and a seeded rough field on top (every wavelength)."""
    z = solid.reference_positions[:, 2]
    v = np.zeros((solid.n_particles, 3))
    v[:, 0] = 1e-3 * np.sin(np.pi * (z - z.min()) / (2 * (z.max() - z.min())))
    v[:, 1] = 2e-4 * np.random.default_rng(1).standard_normal(solid.n_particles)
    v[solid.anchored] = 0.0
    return v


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


def test_one_particle_among_anchors_decays_as_the_exact_solution():
    # Its family mean is the anchors' velocity, 0, whatever it does: dv/dt = -(c / rho) v,
    # v = v0 exp(-c t / rho). E = 1e-6 Pa keeps the bonds' force out of it (10 steps of 2 ms).
    solid = plate(THESIS_PHIC_DAMPING / 50, "split", dt=2e-3, mat=material(1e-6))
    centre = int(np.argmin(np.abs(solid.reference_positions
                                  - solid.reference_positions.mean(axis=0)).sum(axis=1)))
    solid.anchored[:] = True
    solid.anchored[centre] = False
    solid.free[:] = ~solid.anchored
    v0 = np.zeros((solid.n_particles, 3))
    v0[centre] = [1e-3, -2e-3, 5e-4]
    solid.set_state(velocity=v0)
    solid.advance(10 * 2e-3)
    rate = THESIS_PHIC_DAMPING / 50 / RHO  # c h / rho = 0.2 a step
    np.testing.assert_allclose(solid.velocity[centre], v0[centre] * np.exp(-rate * 0.02),
                               rtol=1e-6)
    # the damping's work is the kinetic energy it took
    ke0 = 0.5 * RHO * solid.volume[centre] * (v0[centre] @ v0[centre])
    assert solid.damping_work == pytest.approx(solid.kinetic_energy() - ke0, rel=1e-6)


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
