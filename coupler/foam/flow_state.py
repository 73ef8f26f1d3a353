"""The flow's state: a scene's initial field (thesis eq. 4.18, or a saved turbulent state), and
states saved from a case, loaded onto a scene's mesh and resampled onto another.

A state is a compressed ``.npz`` of U and p in blockMesh order with its mesh (``meta``: nx, ny,
nz, lx, ly, lz). The mesh is one block of uniform cubic cells, so cell index = i + nx*(j + ny*k)
and the centre of cell (i, j, k) is ((i+1/2) dx, (j+1/2) dx, (k+1/2) dx).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from coupler.foam.case_info import read_case_info
from coupler.foam.rigid_plate import fluid_top, plate_top
from coupler.scene import Scene, SceneError

__all__ = ["cell_centres", "initial_velocity", "load_state", "resample_state", "save_state"]


def cell_centres(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell-centre coordinates (x, y, z), each of shape (ncells,), in blockMesh order."""
    d = scene["domain"]
    dx = scene.cell_size
    k, j, i = np.meshgrid(np.arange(d["nz"]), np.arange(d["ny"]), np.arange(d["nx"]), indexing="ij")
    faces = scene.z_faces
    return ((i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx, 0.5 * (faces[:-1] + faces[1:])[k.ravel()])


def initial_velocity(scene: Scene) -> np.ndarray:
    """The initial velocity field, shape (ncells, 3).

    ``thesis`` is eq. 4.18 with z from the bottom wall and L_z the fluid height:
    u = 6 z (L_z - z) / L_z^2 (bulk velocity 1; the thesis's form for L_z = 1),
    v = A_y cos(pi z / 2) sin(2 pi y / L_y), w = A_z sin(pi z / 2) cos(2 pi y / L_y).
    """
    f, d = scene["flow"], scene["domain"]
    x, y, z = cell_centres(scene)
    ly = d["ly"]
    bottom = plate_top(scene)
    z = z - bottom  # from the bottom wall of the fluid (the plate's top)
    lz = fluid_top(scene) - bottom
    u = np.zeros((x.size, 3))
    kind = f["initial"]
    if kind in ("thesis", "laminar"):
        u[:, 0] = 6.0 * z * (lz - z) / lz**2
    elif kind == "uniform":
        u[:, 0] = 1.0
    if kind == "thesis":
        u[:, 1] = f["perturbation_y"] * np.cos(np.pi * z / 2) * np.sin(2 * np.pi * y / ly)
        u[:, 2] = f["perturbation_z"] * np.sin(np.pi * z / 2) * np.cos(2 * np.pi * y / ly)
    u[(z < 0) | (z > lz)] = 0.0  # inside the plate(s)
    if kind == "state":
        u = load_state(scene.resolve(f["initial_state"]), scene)["U"].astype(np.float64)
    if f["noise_amplitude"] > 0:
        rng = np.random.default_rng(f["noise_seed"])
        u += f["noise_amplitude"] * rng.uniform(-1.0, 1.0, size=u.shape)
    return u


def save_state(case_dir: Path, time_name: str, path: Path) -> dict[str, Any]:
    """Save the velocity and pressure of one written time of a case as a compressed .npz."""
    from coupler.foam.fields import read_internal_field

    info = read_case_info(case_dir)
    mesh = info["mesh"]
    n = mesh["nx"] * mesh["ny"] * mesh["nz"]
    u = read_internal_field(case_dir / time_name / "U", n)
    p = read_internal_field(case_dir / time_name / "p", n)
    meta = {**mesh, "reynolds_bulk": info["reynolds_bulk"], "time": float(time_name)}
    np.savez_compressed(path, U=u.astype(np.float32), p=p.astype(np.float32),
                        meta=json.dumps(meta))
    return meta


def resample_state(path: Path, out: Path, nx: int, ny: int, nz: int,
                   lx: float, ly: float, lz: float) -> dict[str, Any]:
    """Write the state at ``path`` resampled onto another uniform channel mesh as ``out``.

    For starting a run on a finer (or other) grid from turbulence: the box is mapped by its
    fractions (x / lx, y / ly, z / lz; a box of another size is stretched), the velocity is
    interpolated trilinearly, periodic in x and y and zero at the walls z = 0 and lz, and
    rescaled to the original bulk velocity; the pressure is interpolated the same way. The
    field is not divergence-free on the new mesh: the solver's first pressure step projects it.
    """
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        u, p = data["U"].astype(np.float64), data["p"].astype(np.float64)
    sx, sy, sz = meta["nx"], meta["ny"], meta["nz"]
    u = u.reshape(sz, sy, sx, 3)
    p = p.reshape(sz, sy, sx)

    def along(n_src: int, n_dst: int, periodic: bool) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
        x = (np.arange(n_dst) + 0.5) / n_dst * n_src - 0.5  # source cell-centre coordinates
        i0 = np.floor(x).astype(int)
        w = x - i0
        if periodic:
            return i0 % n_src, (i0 + 1) % n_src, w
        return i0, i0 + 1, w  # -1 and n_src are the walls (index into a padded array)

    def interpolate(f: np.ndarray, wall_value: float | None) -> np.ndarray:
        for axis, (n_src, n_dst, periodic) in enumerate(((sz, nz, False), (sy, ny, True),
                                                         (sx, nx, True))):
            a, b, w = along(n_src, n_dst, periodic)
            if not periodic:  # pad with the wall value (no slip) or the nearest cell
                first = np.take(f, [0], axis) * 0 + wall_value if wall_value is not None \
                    else np.take(f, [0], axis)
                last = np.take(f, [-1], axis) * 0 + wall_value if wall_value is not None \
                    else np.take(f, [-1], axis)
                f = np.concatenate([first, f, last], axis=axis)
                a, b = a + 1, b + 1
            shape = [1] * f.ndim
            shape[axis] = len(w)
            w = w.reshape(shape)
            f = np.take(f, a, axis) * (1 - w) + np.take(f, b, axis) * w
        return f

    u_new = interpolate(u, 0.0)
    u_new *= u[..., 0].mean() / u_new[..., 0].mean()
    p_new = interpolate(p, None)
    new_meta = {**meta, "nx": nx, "ny": ny, "nz": nz, "lx": lx, "ly": ly, "lz": lz,
                "dx": lx / nx, "resampled_from": {k: meta[k] for k in
                                                  ("nx", "ny", "nz", "lx", "ly", "lz")}}
    np.savez_compressed(out, U=u_new.reshape(-1, 3).astype(np.float32),
                        p=p_new.reshape(-1).astype(np.float32), meta=json.dumps(new_meta))
    return new_meta


def load_state(path: Path, scene: Scene) -> dict[str, np.ndarray]:
    """Load a state saved by :func:`save_state` onto the scene's mesh.

    The state must have the scene's box and grid; or, for a scene with a plate, the box and grid
    of the channel above the plate (a rigid-wall state then starts the flow over the plate, and
    the plate's cells start at rest).
    """
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        u, p = data["U"], data["p"]
    d = scene["domain"]
    state_grading = meta.get("wall_grading", 1.0)
    if not np.isclose(state_grading, d["wall_grading"]):
        if state_grading != 1.0:
            raise SceneError(f"[flow] initial_state = {path.name}: its cells are graded "
                             f"{state_grading:g}:1 towards the walls, the scene's "
                             f"{d['wall_grading']:g}:1; start from a uniform state or one of "
                             "this grading")
        return _onto_graded(path.name, meta, u, p, scene)
    # a state of the scene's own cells (uniform, or a graded run's kept in pieces) as it is
    layers = round(plate_top(scene) / scene.cell_size)
    top_layers = round((d["lz"] - fluid_top(scene)) / scene.cell_size)
    above = {**d, "nz": d["nz"] - layers - top_layers,
             "lz": fluid_top(scene) - plate_top(scene)}
    for target, shift in ((d, 0), (above, layers)):
        if all(np.isclose(meta[k], target[k]) for k in ("nx", "ny", "nz", "lx", "ly", "lz")):
            break
    else:
        raise SceneError(
            f"[flow] initial_state = {path.name}: its mesh ({meta['nx']} x {meta['ny']} x "
            f"{meta['nz']} cells, box {meta['lx']} x {meta['ly']} x {meta['lz']}) fits neither "
            f"the scene's ({d['nx']} x {d['ny']} x {d['nz']}) nor the channel above its plate"
        )
    per_layer = d["nx"] * d["ny"]
    u_full = np.zeros((scene.ncells, 3), dtype=u.dtype)
    p_full = np.zeros(scene.ncells, dtype=p.dtype)
    top = top_layers if shift else 0  # the top plate's cells start at rest too
    end = scene.ncells - top * per_layer
    u_full[shift * per_layer:end] = u
    p_full[shift * per_layer:end] = p
    p_full[:shift * per_layer] = np.tile(p[:per_layer], shift) if shift else p_full[:0]
    if top:
        p_full[end:] = np.tile(p[-per_layer:], top)
    return {"U": u_full, "p": p_full, "meta": meta}


def _onto_graded(name: str, meta: dict, u: np.ndarray, p: np.ndarray,
                 scene: Scene) -> dict[str, np.ndarray]:
    """A uniform state of the scene's box and plane grid onto its wall-graded cells: each
    column interpolated in z, the velocity to zero at the walls, the pressure held at its
    wall cells' values."""
    d = scene["domain"]
    if not all(np.isclose(meta[k], d[k]) for k in ("nx", "ny", "lx", "ly", "lz")):
        raise SceneError(
            f"[flow] initial_state = {name}: its box {meta['lx']} x {meta['ly']} x {meta['lz']} "
            f"and plane grid {meta['nx']} x {meta['ny']} differ from the graded scene's "
            f"({d['lx']} x {d['ly']} x {d['lz']}, {d['nx']} x {d['ny']})")
    plane, nz = d["nx"] * d["ny"], meta["nz"]
    z_state = (np.arange(nz) + 0.5) * meta["lz"] / nz
    faces = scene.z_faces
    z_cells = 0.5 * (faces[:-1] + faces[1:])
    z_u = np.concatenate([[0.0], z_state, [meta["lz"]]])
    u_cols = u.reshape(nz, plane, 3)
    u_cols = np.concatenate([np.zeros((1, plane, 3)), u_cols, np.zeros((1, plane, 3))])
    weights = np.interp(z_cells, z_u, np.arange(z_u.size))  # fractional index per cell
    lo = np.minimum(np.floor(weights).astype(int), z_u.size - 2)
    f = (weights - lo)[:, None, None]
    u_new = (1 - f) * u_cols[lo] + f * u_cols[lo + 1]
    p_cols = p.reshape(nz, plane)
    p_cols = np.concatenate([p_cols[:1], p_cols, p_cols[-1:]])
    p_new = (1 - f[:, :, 0]) * p_cols[lo] + f[:, :, 0] * p_cols[lo + 1]
    return {"U": u_new.reshape(-1, 3).astype(u.dtype), "p": p_new.ravel().astype(p.dtype),
            "meta": meta}
