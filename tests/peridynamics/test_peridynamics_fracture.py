"""Fracture: energy to separate two halves, tension-only breaking, no healing, detachment."""

import numpy as np
import pytest

from peridynamics.body import Body
from peridynamics.cases import separation_work, thesis_material
from peridynamics.solid import Solid


@pytest.mark.parametrize("dimension", ["3d", "plane_stress", "plane_strain"])
def test_separation_work_is_g0_times_area(dimension):
    for calibration in ("lattice", "continuum"):
        mat = thesis_material(2, dimension, calibration)
        work, area, solid = separation_work(mat)
        # every bond crossing the plane is broken, the others intact
        axis = solid.body.thickness_axis
        k = solid.body.lattice_index[:, axis]
        mid = k.max() // 2 + 1
        i, j = solid.bonds.owner(), solid.bonds.partner
        crossing = (k[i] < mid) != (k[j] < mid)
        assert not solid.bonds.intact[crossing].any()
        assert solid.bonds.intact[~crossing].all()
        ratio = work / (mat.fracture_energy * area)
        if calibration == "lattice":
            assert ratio == pytest.approx(1.0, abs=0.02)  # the 2 %
        else:
            # the continuum calibration dissipates the lattice-sum figure (1.15 at m = 2);
            # 4000 increments: each bond's last increment is worth < 0.1 % of its energy
            assert ratio == pytest.approx(mat.lattice_ratios[1], rel=0.005)


def _pair_block(mat):
    body = Body.box((3, 3, 3), mat.spacing)
    body.anchored[:] = True
    return Solid(body, mat)


def test_bonds_break_in_tension_only_and_never_heal():
    mat = thesis_material(2)
    s0 = mat.critical_stretch
    solid = _pair_block(mat)
    x = solid.reference_positions
    # uniform compression to -3 s0: nothing breaks
    solid.set_state(displacement=-3 * s0 * x)
    assert solid.bonds.intact.all()
    assert np.abs(solid.force).max() > 0
    # uniform stretch to 1.5 s0: every bond breaks
    solid.set_state(displacement=1.5 * s0 * x)
    assert not solid.bonds.intact.any()
    assert solid.eroded.all() and (solid.damage == 1.0).all()
    # back to compression, then to the reference: they stay broken, no force at all
    solid.set_state(displacement=-1.0 * s0 * x)
    assert not solid.bonds.intact.any() and np.abs(solid.force).max() == 0.0
    solid.set_state(displacement=0.0 * x)
    assert not solid.bonds.intact.any() and np.abs(solid.force).max() == 0.0


def test_stretch_just_below_and_above_the_critical_stretch():
    mat = thesis_material(2)
    s0 = mat.critical_stretch
    solid = _pair_block(mat)
    x = solid.reference_positions
    solid.set_state(displacement=0.999 * s0 * x)  # isotropic stretch: every bond at 0.999 s0
    assert solid.bonds.intact.all()
    solid.set_state(displacement=1.001 * s0 * x)
    assert not solid.bonds.intact.any()


def test_particle_with_all_bonds_broken_is_detached_and_frozen():
    mat = thesis_material(2)
    body = Body.box((7, 7, 7), mat.spacing)
    solid = Solid(body, mat)
    p = int(np.flatnonzero((body.lattice_index == 3).all(axis=1))[0])
    u = np.zeros((body.n_particles, 3))
    u[p, 2] = 10 * mat.spacing  # pulled far out of the block
    solid.set_state(displacement=u)
    assert solid.eroded[p] and solid.damage[p] == 1.0
    assert solid.eroded.sum() == 1
    # its former neighbours lost the bond to p only: 0 < damage < 1
    i, j = solid.bonds.owner(), solid.bonds.partner
    nbrs = np.union1d(j[i == p], i[j == p])
    assert ((solid.damage[nbrs] > 0) & (solid.damage[nbrs] < 0.1)).all()
    loads = np.zeros((body.n_particles, 3))
    loads[p] = 1e6  # a load on a detached particle does nothing
    solid.set_loads(loads)
    for _ in range(5):
        solid.step()
    assert solid.displacement[p, 2] == 10 * mat.spacing
    assert (solid.velocity[p] == 0).all()
