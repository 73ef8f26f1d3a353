"""The quasi-static plate (``Solid(dynamics='quasi-static')``, ``peridynamics.quasi_static``).

Each ``advance`` puts the plate in equilibrium under its loads (modified Newton, conjugate
gradients preconditioned by the intact lattice's Fourier inverse), breaks what that stretches
beyond s0 and detaches what comes loose. The plates: the thesis's material and lattice
(``peridynamics.cases``), 12 free layers over 2 anchored ones, periodic in-plane.
"""

from __future__ import annotations

import numpy as np
import pytest

from peridynamics import kernels as K
from peridynamics.cases import (
    relax_shear_plate,
    shear_chain_displacement,
    shear_plate,
    thesis_material,
)
from peridynamics.quasi_static import LatticeInverse, QuasiStaticError
from peridynamics.solid import Solid


def _sheared(dimension: str, traction: float, fracture_energy: float | None = None,
             **options) -> Solid:
    material = thesis_material(dimension=dimension, fracture_energy=fracture_energy)
    solid = shear_plate(material, dynamics="quasi-static", threads=1, **options)
    loads = np.zeros((solid.n_particles, 3))
    loads[solid.body.layer(-1), 0] = traction / material.spacing
    solid.set_loads(loads)
    return solid


def _layers(solid: Solid) -> np.ndarray:
    k = solid.body.lattice_index[:, solid.body.thickness_axis]
    return np.array([solid.displacement[k == i, 0].mean() for i in range(k.max() + 1)])


@pytest.mark.parametrize("dimension", ["3d", "plane_strain"])
def test_the_sheared_plate_takes_the_lattices_analytic_deflection(dimension):
    # 1e-4 Pa (strains of 1e-6): the linearised lattice's layered chain
    # (cases.shear_chain_displacement, its own C44 and incomplete families) is exact to the
    # strain squared; the solve's residual is 1e-6 of the load at most
    solid = _sheared(dimension, 1e-4)
    solid.advance(0.01)
    reference = shear_chain_displacement(solid.material, 1e-4)
    assert np.abs(_layers(solid) - reference).max() < 1e-8 * np.abs(reference).max()
    assert solid.quasi_static.last_residual < 1e-6
    # across the shear only the PMB's second order moves: the wall-normal displacement is
    # below the strain times the shear's (gamma = 5e-6 here)
    gamma = reference[-1] / (12 * solid.material.spacing)
    assert np.abs(solid.displacement[:, 1:]).max() < gamma * np.abs(reference).max()


@pytest.mark.parametrize("dimension", ["3d", "plane_strain"])
def test_at_finite_strain_it_is_the_inertial_solvers_damped_static_state(dimension):
    # 1 Pa on E = 50 Pa (strains of 5 %): the PMB's geometric nonlinearity moves the top off
    # the linear chain by 5e-4; the inertial solver, damped to rest (cases.relax_shear_plate,
    # critical damping of the shear mode), comes to the same state within 1e-4
    solid = _sheared(dimension, 1.0)
    solid.advance(0.01)
    top = _layers(solid)[-1]
    linear = shear_chain_displacement(solid.material, 1.0)[-1]
    assert abs(top - linear) > 1e-4 * abs(linear)
    relaxed, _ = relax_shear_plate(solid.material, 1.0)
    assert top == pytest.approx(relaxed, rel=1e-4)
    assert solid.quasi_static.last_residual < 1e-6


def test_the_lattice_inverse_inverts_the_intact_stiffness():
    # (V A)^-1 applied to V A x gives x back, on a plate with 3 periodic sites too few for
    # a family to be whole in-plane (5 x 7 x 14: its images are in the blocks)
    material = thesis_material()
    solid = shear_plate(material, width=5, dynamics="quasi-static", threads=1)
    inverse = LatticeInverse.of(solid)
    assert inverse is not None
    free = np.flatnonzero(solid.free)
    x = np.random.default_rng(3).standard_normal((len(free), 3))
    w, out = np.zeros((solid.n_particles, 3)), np.zeros((solid.n_particles, 3))
    w[free] = x
    b = solid.bonds
    K.tangent_stiffness_product(np.zeros_like(w), w, solid.volume, b.indptr, b.partner, b.bond,
                                b.chunk_start, b.inverse_length, solid._cbeta, material.spacing,
                                out)  # at rest: the stiffness the inverse inverts
    back = inverse.apply(-solid.volume[free, None] * out[free], free)
    assert np.abs(back - x).max() < 1e-9 * np.abs(x).max()


def test_a_restart_continues_the_quasi_static_run_bit_for_bit(tmp_path):
    # a brittle variant (G0 / 1e4: s0 = 1.03e-3, bonds break at strains of 0.1 %, a soil's):
    # 0.01 Pa of shear over the top and a patch of 2 x 2 particles at 0.056-0.084 Pa, which
    # breaks bonds in the second window (142 over 12 rounds), then holds
    solid = _sheared("3d", 0.01, fracture_energy=1.32e-7)
    li = solid.body.lattice_index
    top = solid.body.layer(-1)
    patch = top & (li[:, 0] < 2) & (li[:, 1] < 2)

    def window(s: Solid, k: int) -> None:
        loads = np.zeros((s.n_particles, 3))
        loads[top, 0] = 0.01 / s.material.spacing
        loads[patch, 0] = 0.07 * (1.0 + 0.2 * np.sin(k)) / s.material.spacing
        s.set_loads(loads)
        s.advance(0.01)

    window(solid, 0)
    solid.save(tmp_path / "s.h5")
    again = Solid.load(tmp_path / "s.h5")
    assert again.dynamics == "quasi-static"
    for k in range(1, 4):
        window(solid, k)
        window(again, k)
    assert solid.bonds_broken > 100
    for name in ("displacement", "velocity", "damage", "eroded"):
        np.testing.assert_array_equal(getattr(again, name), getattr(solid, name))


def test_a_fragment_no_bond_holds_to_the_anchors_detaches():
    # cut a block of 3 x 3 x 4 top particles out of the plate (every bond from it to the rest
    # broken): it has no equilibrium under the flow's load, so it leaves as eroded
    solid = _sheared("3d", 0.01, width=9)
    li = solid.body.lattice_index
    block = (li[:, 0] < 3) & (li[:, 1] < 3) & (li[:, 2] >= 10)
    b = solid.bonds
    owner = b.owner()
    cut = block[owner] != block[b.partner]
    solid.set_bond_states(b.bond[:, 3].astype(bool) & ~cut)
    solid.bonds_broken = int(cut.sum())
    solid.detach_fragments()
    np.testing.assert_array_equal(solid.eroded, block)
    solid.advance(0.01)
    assert solid.quasi_static.last_residual < 1e-6
    assert not solid.free[block].any()


def test_a_solve_that_does_not_converge_stops_naming_the_setting():
    solid = _sheared("3d", 1.0, quasi_static_iterations=1)
    solid.quasi_static.inverse = None  # the diagonal preconditioner needs many iterations
    # one CG iteration a Newton step on the diagonal: the residual stalls, nothing breaks
    with pytest.raises(QuasiStaticError, match=r"did not halve the residual.*cap of 1 "
                                               r"iterations in \d+ of \d+ steps.*raise \[solid\] "
                                               r"quasi_static_iterations"):
        solid.advance(0.01)


def test_breaking_that_goes_on_past_the_rounds_stops_as_a_cascade():
    # the brittle variant (s0 = 0.0103) under 0.6 Pa of uniform shear (about 1.5x what
    # stretches the diagonal bonds to s0): bonds break all over a layer, each break loading
    # the next
    solid = _sheared("3d", 0.6, fracture_energy=1.32e-5, quasi_static_rounds=2)
    with pytest.raises(QuasiStaticError, match=r"breaking cascades: round 2 still broke \d+ "
                                               r"bonds.*quasi_static_rounds"):
        solid.advance(0.01)
    assert solid.bonds_broken > 0


def test_an_unanchored_body_is_refused():
    material = thesis_material()
    with pytest.raises(ValueError, match="needs anchored particles"):
        shear_plate(material, anchored_layers=0, dynamics="quasi-static")


def _notched_strip(**options) -> tuple[Solid, np.ndarray]:
    """A plane-stress strip of the thesis's material, 20 sites wide (periodic) and 12 + 2
    anchored high, its bonds across the mid-height plane cut over half the width (a periodic
    row of notches); and the mask of its top layer."""
    from peridynamics.body import Body

    material = thesis_material(dimension="plane_stress", thickness=1.04e-3)
    body = Body.box((20, 14), material.spacing, periodic=(True, False, False),
                    anchored_layers=2)
    solid = Solid(body, material, threads=1, **options)
    li, b = solid.body.lattice_index, solid.bonds
    owner = b.owner()
    below = li[:, 1] < 8
    notch = (below[owner] != below[b.partner]) & (np.maximum(li[owner, 0],
                                                             li[b.partner, 0]) < 10)
    solid.set_bond_states(b.bond[:, 3].astype(bool) & ~notch)
    solid.bonds_broken = int(notch.sum())
    return solid, solid.body.layer(-1)


def _pulled(solid: Solid, top: np.ndarray, traction: float) -> None:
    loads = np.zeros((solid.n_particles, 3))
    loads[top, 1] = traction / solid.material.spacing
    solid.set_loads(loads)


def test_a_notched_strip_in_tension_breaks_at_the_load_a_slow_dynamic_run_breaks_it():
    # quasi-static: the traction raised 1 % a window until the strip comes apart: past the
    # last equilibrium the crack runs (the bonds Newton's last iterate overstretches break,
    # round after round) and the part above it detaches, the top layer with it
    quasi, top = _notched_strip(dynamics="quasi-static", quasi_static_rounds=10_000)
    traction = 1.0
    while not quasi.eroded.any():
        _pulled(quasi, top, traction)
        quasi.advance(0.01)
        traction *= 1.01
        assert traction < 10.0, "the strip did not come apart"
    traction /= 1.01
    assert quasi.eroded[top].all() and not quasi.eroded[quasi.anchored].any()

    # inertial, the traction ramped by 1 Pa in 40 s (about 80 periods of the strip's first
    # tensile mode, pi sqrt(E / rho_s) / (2 h) = 12.6 / s) with an absolute damping c_b = 2e4
    # (about a sixth of that mode's critical damping): the load when it comes apart, within
    # 0.5 % of the quasi-static one (a 20 s ramp: 1.2 %; c_b = 5e3 overshoots, 7 % early)
    dynamic, top = _notched_strip(background_damping=2e4)
    t = 0.0
    while not dynamic.eroded.any():  # the part above the crack detaches as one fragment
        _pulled(dynamic, top, t / 40.0)
        dynamic.step()
        t += dynamic.time_step
        assert t < 120.0, "the strip did not come apart"
    assert dynamic.eroded[top].all() and not dynamic.eroded[dynamic.anchored].any()
    assert traction == pytest.approx(t / 40.0, rel=0.05)
