"""Resampling a saved flow state onto another channel mesh (coupler.foam.flow_state.resample_state)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coupler.foam.flow_state import resample_state

LX, LY, LZ = 1.2, 0.6, 1.0


def smooth_state(path, nx, ny, nz):
    """u = z (1 - z) (1 + 0.3 sin(2 pi x / lx) cos(2 pi y / ly)) at the cell centres."""
    x = (np.arange(nx) + 0.5) * LX / nx
    y = (np.arange(ny) + 0.5) * LY / ny
    z = (np.arange(nz) + 0.5) * LZ / nz
    zz, yy, xx = np.meshgrid(z, y, x, indexing="ij")
    ux = exact(xx, yy, zz)
    u = np.stack([ux, 0.1 * ux, np.zeros_like(ux)], axis=-1).reshape(-1, 3)
    meta = {"nx": nx, "ny": ny, "nz": nz, "lx": LX, "ly": LY, "lz": LZ, "dx": LX / nx,
            "reynolds_bulk": 100.0, "time": 0.0}
    np.savez(path, U=u, p=ux.reshape(-1), meta=json.dumps(meta))


def exact(x, y, z):
    return z * (1 - z) * (1 + 0.3 * np.sin(2 * np.pi * x / LX) * np.cos(2 * np.pi * y / LY))


def resampled_error(tmp_path, n):
    src, out = tmp_path / f"s{n}.npz", tmp_path / f"o{n}.npz"
    smooth_state(src, 2 * n, n, 2 * n)
    resample_state(src, out, 48, 24, 40, LX, LY, LZ)
    with np.load(out) as d:
        u = d["U"][:, 0].astype(float).reshape(40, 24, 48)
    x = (np.arange(48) + 0.5) * LX / 48
    y = (np.arange(24) + 0.5) * LY / 24
    z = (np.arange(40) + 0.5) * LZ / 40
    zz, yy, xx = np.meshgrid(z, y, x, indexing="ij")
    ref = exact(xx, yy, zz)
    return np.abs(u / u.mean() - ref / ref.mean()).max()


def test_resampling_onto_the_same_mesh_is_the_identity(tmp_path):
    smooth_state(tmp_path / "a.npz", 12, 6, 10)
    resample_state(tmp_path / "a.npz", tmp_path / "b.npz", 12, 6, 10, LX, LY, LZ)
    with np.load(tmp_path / "a.npz") as a, np.load(tmp_path / "b.npz") as b:
        np.testing.assert_allclose(b["U"], a["U"], rtol=0, atol=1e-7)  # float32 storage
        assert json.loads(str(b["meta"]))["resampled_from"]["nx"] == 12


def test_trilinear_resampling_converges_at_second_order(tmp_path):
    # Source grids of 12 and 24 cells per unit length onto a 48 x 24 x 40 mesh: the error of a
    # smooth field falls about fourfold per halving of the source spacing.
    coarse, fine = resampled_error(tmp_path, 6), resampled_error(tmp_path, 12)
    order = np.log2(coarse / fine)
    assert coarse < 0.15  # 12 x 6 x 12 source cells for a field of one wavelength per box
    assert order == pytest.approx(2.0, abs=0.4)


def test_resampling_keeps_the_bulk_velocity_and_no_slip(tmp_path):
    smooth_state(tmp_path / "a.npz", 16, 8, 12)
    meta = resample_state(tmp_path / "a.npz", tmp_path / "b.npz", 30, 15, 25, 1.25, 0.625, LZ)
    with np.load(tmp_path / "a.npz") as a, np.load(tmp_path / "b.npz") as b:
        assert b["U"][:, 0].mean() == pytest.approx(a["U"][:, 0].mean(), rel=1e-6)
        u = b["U"][:, 0].reshape(25, 15, 30)
    # the first cell centre sits dz/2 from the wall: the profile there is about half the next
    assert 0 < u[0].mean() < 0.6 * u[1].mean()
    assert meta["nx"] == 30 and meta["lx"] == 1.25
