"""The bond pass in stencil form against the CSR pass: same forces, breaks, energies, damage."""

import numba
import numpy as np
import pytest

from peridynamics import kernels as K
from peridynamics.body import Body
from peridynamics.material import PMBMaterial
from peridynamics.neighbours import build_bonds
from peridynamics.solid import Solid
from peridynamics.stencil import StencilBonds

DX = 1.0e-3


def _material(dimension="3d"):
    return PMBMaterial(youngs_modulus=50.0, density=5000.0, fracture_energy=1.32e-3, spacing=DX,
                       horizon_ratio=2.0, dimension=dimension)


def _body(case):
    """Full boxes with every periodicity, a 2D body, and a box with holes (sites missing)."""
    if case == "holes":
        mask = np.random.default_rng(3).random((9, 8, 7)) > 0.15
        return Body.from_mask(mask, DX, periodic=(True, False, False)), "3d"
    shapes = {"free": ((9, 8, 7), (False, False, False)),
              "xy": ((9, 8, 7), (True, True, False)),
              "xz": ((7, 6, 8), (True, False, True)),
              "xyz": ((6, 7, 5), (True, True, True)),
              "2d": ((12, 9), (True, False, False))}
    shape, periodic = shapes[case]
    return Body.box(shape, DX, periodic=periodic), "3d" if len(shape) == 3 else "plane_strain"


def _both_passes(case, stretch):
    """One CSR pass and one stencil pass on the same random state near the critical stretch."""
    body, dimension = _body(case)
    mat = _material(dimension)
    bonds = build_bonds(body, mat)
    n = body.n_particles
    rng = np.random.default_rng(0)
    s0 = mat.critical_stretch
    u = rng.normal(size=(n, 3)) * DX * s0 * stretch
    v = rng.normal(size=(n, 3))
    if dimension != "3d":
        u[:, 2] = v[:, 2] = 0.0
    vol = mat.particle_volume * (1.0 + 0.1 * rng.random(n))
    cbeta = mat.micromodulus * bonds.beta
    stencil = StencilBonds(body, bonds, mat.horizon_ratio, DX, cbeta, vol)  # states read here
    before = bonds.intact.copy()
    nchunk = len(bonds.chunk_start) - 1
    csr = {"force": np.zeros((n, 3)), "vsum": np.zeros((n, 3))}
    energy, broken, released = np.zeros(nchunk), np.zeros(nchunk, np.int64), np.zeros(nchunk)
    K.bond_forces(u, vol, bonds.indptr, bonds.partner, bonds.bond, bonds.chunk_start,
                  bonds.bond_length, bonds.inverse_length, cbeta, DX, s0, csr["force"], energy,
                  broken, released, v, bonds.beta, csr["vsum"], True)
    csr.update(energy=energy.sum(), released=released.sum(), n_new=int(broken.sum()),
               broken=np.flatnonzero(before & ~bonds.intact))
    st = {"force": np.zeros((n, 3)), "vsum": np.zeros((n, 3))}
    st["energy"], st["released"], st["n_new"] = stencil.bond_forces(
        u, v, s0, st["force"], st["vsum"], True)
    st["broken"] = np.sort(stencil.broken_csr)
    return body, bonds, vol, stencil, csr, st


@pytest.mark.parametrize("case", ["free", "xy", "xz", "xyz", "2d", "holes"])
def test_stencil_pass_equals_the_csr_pass(case):
    body, bonds, vol, stencil, csr, st = _both_passes(case, stretch=0.7)
    assert csr["n_new"] > 10 and st["n_new"] == csr["n_new"]  # some bonds broke, the same ones
    assert np.array_equal(st["broken"], csr["broken"])
    # another summation order only: round-off of the largest force
    for key in ("force", "vsum"):
        scale = np.abs(csr[key]).max()
        assert np.abs(st[key] - csr[key]).max() <= 1e-13 * scale, key
    for key in ("energy", "released"):
        assert st[key] == pytest.approx(csr[key], rel=1e-13), key
    # action = reaction: the bond forces times the volumes sum to zero
    fv = st["force"] * vol[:, None]
    assert np.abs(fv.sum(axis=0)).max() <= 1e-13 * np.abs(fv).sum(axis=0).max()
    # the intact family volume of the particles the breaks touched, as the CSR pass sums it
    expect = np.zeros(body.n_particles)
    K.intact_family_volume(vol, bonds.indptr, bonds.partner, bonds.bond, bonds.chunk_start,
                           bonds.beta, expect)
    got = np.full(body.n_particles, -1.0)
    stencil.intact_volume(stencil.touched, got)
    assert len(stencil.touched) > 0
    assert np.allclose(got[stencil.touched], expect[stencil.touched], rtol=1e-14, atol=0)


def test_stencil_pass_does_not_depend_on_the_thread_count():
    results = []
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            *_, st = _both_passes("xy", stretch=0.7)
        finally:
            numba.set_num_threads(before)
        results.append(st)
    for key in ("force", "vsum", "broken"):
        assert np.array_equal(results[0][key], results[1][key]), key
    assert results[0]["energy"] == results[1]["energy"]


def test_a_stretched_solid_breaks_and_detaches_the_same_with_either_kernel():
    """Whole runs: a bar pulled apart, stencil against CSR, to round-off of the trajectories."""
    mat = _material()
    runs = {}
    for kernel in ("stencil", "csr"):
        body = Body.box((14, 5, 5), DX, periodic=(False, True, True))
        body.anchored[body.lattice_index[:, 0] < 2] = True
        solid = Solid(body, mat, damping=1000.0, bond_kernel=kernel)
        pull = body.lattice_index[:, 0] >= 12
        loads = np.zeros((body.n_particles, 3))
        loads[pull, 0] = 40.0 * mat.youngs_modulus * mat.critical_stretch / DX
        solid.set_loads(loads)
        for _ in range(400):
            solid.step()
        runs[kernel] = solid
    a, b = runs["stencil"], runs["csr"]
    assert b.bonds_broken > 100 and a.bonds_broken == b.bonds_broken
    assert np.array_equal(a.bonds.bond, b.bonds.bond)
    assert np.array_equal(a.eroded, b.eroded)
    scale = np.abs(b.displacement).max()
    assert np.abs(a.displacement - b.displacement).max() <= 1e-9 * scale
    assert np.allclose(a.damage, b.damage, rtol=0, atol=1e-12)


def test_unknown_bond_kernel_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="bond_kernel = 'fast'.*stencil.*csr"):
        Solid(Body.box((5, 5, 5), DX), _material(), bond_kernel="fast")
