"""Bond families: cell-list build, periodic minimum image, compact storage, conflict-free chunks."""

import numpy as np
import pytest

from peridynamics.body import Body
from peridynamics.cases import thesis_material
from peridynamics.neighbours import build_bonds


def _pairs(body, bonds):
    i = bonds.owner()
    j = bonds.partner.astype(np.int64)
    return i, j


def test_every_pair_within_the_horizon_is_bonded_once_in_a_periodic_box():
    mat = thesis_material(2)
    body = Body.box((6, 7, 5), mat.spacing, periodic=(True, True, True))
    bonds = build_bonds(body, mat)
    i, j = _pairs(body, bonds)
    # brute force with the minimum image
    idx = body.lattice_index
    d = idx[None, :, :] - idx[:, None, :]
    shape = np.array(body.shape)
    d = d - shape * np.round(d / shape)
    r2 = (d * d).sum(axis=2)
    expected = {(a, b) for a, b in zip(*np.nonzero((r2 > 0) & (r2 < 6.25)), strict=True) if a < b}
    got = {(min(a, b), max(a, b)) for a, b in zip(i, j, strict=True)}
    assert got == expected
    assert len(got) == len(i)  # no bond stored twice
    # the stored offset is the minimum image from owner to partner
    off = bonds.bond[:, :3].astype(np.int64)
    wrapped = (idx[i] + off) % shape
    assert np.array_equal(wrapped, idx[j])
    # every particle of a periodic box has the full family: 80 bonds for m = 2
    per = np.bincount(np.concatenate([i, j]), minlength=body.n_particles)
    assert (per == 80).all()


def test_free_surfaces_have_fewer_bonds_and_2d_stays_in_plane():
    mat = thesis_material(2)
    body = Body.box((7, 7, 7), mat.spacing)
    bonds = build_bonds(body, mat)
    i, j = _pairs(body, bonds)
    per = np.bincount(np.concatenate([i, j]), minlength=body.n_particles)
    centre = np.flatnonzero((body.lattice_index == 3).all(axis=1))[0]
    assert per[centre] == 80 and per.min() < 80
    mat2 = thesis_material(2, "plane_strain")
    b2 = build_bonds(Body.box((7, 7), mat2.spacing), mat2)
    assert (b2.bond[:, 2] == 0).all()


def test_bond_storage_is_compact():
    mat = thesis_material(2)
    bonds = build_bonds(Body.box((12, 12, 6), mat.spacing, periodic=(True, True, False)), mat)
    # int32 partner + 4 int8 (offset, state) + indptr share: the aim is <= 40 bytes
    assert bonds.bytes_per_bond < 8.5
    assert bonds.partner.dtype == np.int32 and bonds.bond.dtype == np.int8


def test_chunks_make_the_bond_loops_conflict_free():
    mat = thesis_material(2)
    body = Body.box((20, 6, 6), mat.spacing, periodic=(True, True, False))
    bonds = build_bonds(body, mat)
    cs = bonds.chunk_start
    nchunk = len(cs) - 1
    assert nchunk >= 2 and nchunk % 2 == 0
    i, j = _pairs(body, bonds)
    ci = np.searchsorted(cs, i, side="right") - 1
    cj = np.searchsorted(cs, j, side="right") - 1
    # a bond owned in chunk c touches only c and c + 1 (cyclic)
    assert np.all((cj == ci) | (cj == (ci + 1) % nchunk))


def test_short_periodic_axis_is_refused():
    mat = thesis_material(2)
    with pytest.raises(ValueError, match="periodic axis x"):
        build_bonds(Body.box((4, 6, 6), mat.spacing, periodic=(True, False, False)), mat)


def test_body_from_function_and_mask():
    mat = thesis_material(2)
    body = Body.from_function(
        lambda x, y, z: (x - 5e-3) ** 2 + (y - 5e-3) ** 2 < 16e-6,
        (11, 11, 3),
        mat.spacing,
        anchored=lambda x, y, z: z < 0.5 * mat.spacing,
    )
    assert 0 < body.n_particles < 11 * 11 * 3
    assert body.anchored.sum() == body.n_particles // 3
    with pytest.raises(ValueError, match="spacing"):
        Body.box((3, 3, 3), -1.0)
