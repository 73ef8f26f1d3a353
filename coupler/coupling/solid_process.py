"""The solid process: the numba peridynamics solver of a coupled case, driven by the coupler.

Run as its own process (``erosim-solid-server CASE`` or ``python -m coupler.coupling.solid_process CASE``),
as a cluster job script would. It builds the plate of the case's scene, connects to the
coupler (socket ``exchange/solid.sock`` or frame files in ``exchange/solid/``), and serves:
LOADS -> advance the window under those loads, answer STATE (a LOADS of duration 0 is a query:
the solid takes neither its loads nor its added density, so that the coupler's first look at a
restarted solid leaves it as its checkpoint kept it, bit for bit); SAVE -> write a checkpoint,
answer SAVE; STOP -> answer BYE and exit. An unstable solid answers ERROR with the reason and exits 1.
Everything is SI.

What the coupler sends is checked before the solid touches it; anything wrong is answered with
ERROR naming the frame, and the process exits 1 with the same message:

- a frame longer than the largest the solid takes (LOADS with the added density for its
  particles; a SAVE path) is refused before it is read (``Link.max_payload``);
- a LOADS whose payload does not decode, whose particle count is not the solid's, whose loads,
  added density or duration are NaN or Inf (or negative, for the density and the duration), or
  whose duration exceeds :data:`LONGEST_WINDOWS` of the case's longest window;
- a SAVE whose path is empty, not UTF-8 or cannot be written (``solid: cannot write the
  checkpoint PATH: ...``; the solid's earlier checkpoints are other files and stay as they are);
- a STOP with a payload, and any other kind.

A closed connection or a coupler that stops answering for the exchange timeout ends it too.
"""

from __future__ import annotations

import argparse
import errno
import os
import socket
import sys
import time
from pathlib import Path

import numpy as np

from coupler.coupling.plate import Plate, plate_from_scene
from coupler.exchange.protocol import Hello, Kind, Loads, ProtocolError, State
from coupler.exchange.transport import FileLink, Link, SocketLink
from coupler.foam.case_info import case_scene
from coupler.memory import keep_freed_memory
from peridynamics.build import solid_from
from peridynamics.quasi_static import QuasiStaticError
from peridynamics.solid import RESTART_ARRAYS, InstabilityError, Solid

__all__ = ["LONGEST_WINDOWS", "build_solid", "connect", "loads_payload_bytes", "loads_problem", "main",
           "serve"]

LONGEST_WINDOWS = 100
"""A LOADS may ask for at most this many of the case's longest windows (``window_steps`` fluid
steps of ``max_dt``): the margin keeps restarts that lengthen the windows, while a duration no run
needs (a corrupt frame) is refused instead of computed for hours."""

SAVE_PATH_BYTES = 4096
"""The longest SAVE payload (a checkpoint path; PATH_MAX on Linux) [bytes]."""


def build_solid(plate: Plate, scene_solid: dict) -> Solid:
    """The Solid of a plate with the scene's [solid] settings."""
    return solid_from(plate.body, plate.material, scene_solid)


def connect(case: Path, exchange: dict) -> Link:
    """Connect to the coupler's solid link, retrying until the exchange timeout."""
    timeout = float(exchange["timeout"])
    if exchange["transport"] == "file":
        return FileLink(case / exchange["directory"] / "solid", me="solid", peer="coupler",
                           timeout=timeout)
    path = case / Path(exchange["address"]).parent / "solid.sock"
    deadline = time.monotonic() + timeout
    while True:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(str(path))
            return SocketLink(sock, peer="coupler", timeout=timeout, me="solid")
        except OSError:
            sock.close()
            if time.monotonic() > deadline:
                raise ProtocolError(f"no coupler listening on {path} after {timeout:g} s") \
                    from None
            time.sleep(0.05)


class BrokenBonds:
    """The bonds that broke in a window, found without a pass over all bonds.

    With the stencil bond pass the solid lists what each pass broke (``Solid.break_log``).
    With the CSR pass: the intact flags of the last window that broke bonds, compared only when
    the solid's count of broken bonds moved (3.75 M bonds: ~10 ms a pass).
    """

    def __init__(self, solid: Solid) -> None:
        self.solid = solid
        self.count = solid.bonds_broken
        if solid.bond_kernel == "stencil":
            solid.break_log = []
        else:
            self.intact = solid.bonds.intact.copy()

    def since_last(self) -> np.ndarray:
        """Indices of the bonds broken since the last call (ascending)."""
        if self.solid.bonds_broken == self.count:
            return np.zeros(0, dtype=np.int64)
        if self.solid.break_log is not None:
            broke = np.sort(np.concatenate(self.solid.break_log))
            self.solid.break_log.clear()
            self.count = self.solid.bonds_broken
            return broke
        now = self.solid.bonds.intact
        broke = np.flatnonzero(self.intact & ~now)
        self.intact, self.count = now, self.solid.bonds_broken
        return broke


def _state(solid: Solid, substeps: int, broke: np.ndarray) -> State:
    bonds = solid.bonds
    owner = np.searchsorted(bonds.indptr, broke, side="right") - 1
    partner = bonds.partner[broke].astype(np.int64)
    # deformed bond vector: lattice offset (minimum image) plus the relative displacement
    vector = (bonds.bond[broke, :3].astype(float) * solid.material.spacing
              + solid.displacement[partner] - solid.displacement[owner])
    return State(solid.time, substeps, solid.positions, solid.velocity, solid.damage,
                 solid.eroded, np.column_stack([owner.astype(np.int64), partner]), vector,
                 solid.kinetic_energy(), solid.strain_energy)


def loads_payload_bytes(n_particles: int) -> int:
    """The LOADS payload for ``n_particles`` with the added density: the longest a solid takes."""
    return 16 + 32 * n_particles


def _first_non_finite(values: np.ndarray) -> tuple[int, float] | None:
    """(particle, value) of the first NaN or Inf of a per-particle array; None if all finite."""
    bad = ~np.isfinite(values)
    if not bad.any():
        return None
    flat = int(np.flatnonzero(bad.reshape(len(values), -1).any(axis=1))[0])
    row = np.atleast_1d(values[flat])
    return flat, float(row[~np.isfinite(row)][0])


def loads_problem(loads: Loads, n_particles: int, longest_window: float | None) -> str | None:
    """What makes a decoded LOADS unusable for a solid of ``n_particles``; None if nothing.

    ``longest_window`` [s] is the case's longest window (None: not bounded). Only reads the
    values: a LOADS that passes reaches the solid unchanged.
    """
    if loads.loads.shape != (n_particles, 3):
        return f"LOADS for {len(loads.loads)} particles; the solid has {n_particles}"
    if not np.isfinite(loads.duration) or loads.duration < 0:
        return (f"LOADS from the coupler: the window duration is {loads.duration} s (expected a "
                "finite duration >= 0)")
    if longest_window is not None and loads.duration > LONGEST_WINDOWS * longest_window:
        return (f"LOADS from the coupler: the window duration {loads.duration:g} s exceeds "
                f"{LONGEST_WINDOWS} of the case's longest windows ({longest_window:g} s: "
                "window_steps steps of max_dt)")
    bad = _first_non_finite(loads.loads)
    if bad is not None:
        return (f"LOADS from the coupler: the load on particle {bad[0]} is {bad[1]} (expected "
                "finite values in N/m^3)")
    if loads.added_density is not None:
        rho_a = loads.added_density
        bad = _first_non_finite(rho_a)
        if bad is None and (rho_a < 0).any():
            i = int(np.flatnonzero(rho_a < 0)[0])
            bad = i, float(rho_a[i])
        if bad is not None:
            return (f"LOADS from the coupler: the added density of particle {bad[0]} is "
                    f"{bad[1]} (expected finite values >= 0 in kg/m^3)")
    return None


def _save_path(link: Link, payload: bytes) -> Path:
    """The checkpoint path of a SAVE payload; refused when empty, not UTF-8 or with NUL."""
    try:
        text = payload.decode()
    except UnicodeDecodeError:
        link.fail("SAVE from the coupler: the checkpoint path is not UTF-8")
    if not text or "\0" in text:
        link.fail(f"SAVE from the coupler: {'a NUL byte in' if text else 'an empty'} "
                     "checkpoint path")
    return Path(text)


def _save(solid: Solid, path: Path) -> str | None:
    """Write the solid's checkpoint; what went wrong, or None.

    HDF5 does not fail cleanly on a full disk (its errors surface as a RuntimeError from a
    close, or it aborts the process), so the free space is checked first against twice the
    state's raw size; the half-written temporary file of a failed write is removed.
    """
    need = 2 * (sum(np.asarray(getattr(solid, k)).nbytes for k in RESTART_ARRAYS)
                + solid.bonds.n_bonds // 8) + (16 << 10)
    try:
        stat = os.statvfs(path.parent)
        if stat.f_bavail * stat.f_frsize < need:
            return (f"[Errno {errno.ENOSPC}] {os.strerror(errno.ENOSPC)} "
                    f"({stat.f_bavail * stat.f_frsize} bytes free, about {need} needed)")
        solid.save(path)
    except (OSError, RuntimeError) as exc:
        try:
            path.with_suffix(path.suffix + ".tmp").unlink(missing_ok=True)
        except OSError:
            pass  # no folder to clean up
        return str(exc)
    return None


def serve(solid: Solid, link: Link, longest_window: float | None = None) -> int:
    """Answer the coupler until STOP; returns the exit code.

    ``longest_window`` [s]: the case's longest coupling window, which bounds a LOADS duration
    (:data:`LONGEST_WINDOWS` of them); None: not bounded.
    """
    link.max_payload = max(loads_payload_bytes(solid.n_particles), SAVE_PATH_BYTES)
    link.send(Kind.HELLO, Hello(Hello.ROLE_SOLID, 1, solid.time, "peridynamics").encode())
    link.expect(Kind.HELLO, Hello.decode)
    broken = BrokenBonds(solid)
    while True:
        kind, payload = link.receive()
        if kind == Kind.LOADS:
            try:
                loads = Loads.decode(payload)
            except ProtocolError as exc:
                link.fail(f"LOADS from the coupler: {exc}")
            problem = loads_problem(loads, solid.n_particles, longest_window)
            if problem is not None:
                link.fail(problem)
            try:
                substeps = 0
                if loads.duration > 0:  # duration 0: the state as it is (see the module)
                    if loads.added_density is not None:
                        solid.set_added_density(loads.added_density)
                    solid.set_loads(loads.loads)
                    substeps = solid.advance(loads.duration)
            except (InstabilityError, QuasiStaticError, ValueError) as exc:
                link.fail(str(exc))  # the link says "solid: " before it
            link.send(Kind.STATE, _state(solid, substeps, broken.since_last()).parts())
        elif kind == Kind.SAVE:
            path = _save_path(link, payload)
            problem = _save(solid, Path(path))
            if problem is not None:
                link.fail(f"cannot write the checkpoint {path}: {problem}")
            link.send(Kind.SAVE)
        elif kind == Kind.STOP:
            if payload:
                link.fail(f"STOP from the coupler carries {len(payload)} payload bytes; "
                             "STOP is empty")
            link.send(Kind.BYE)
            return 0
        else:
            link.fail(f"the solid does not take {kind.name}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="erosim-solid-server", description=__doc__)
    parser.add_argument("case", help="the coupled case folder (erosim case)")
    parser.add_argument("--restart", default=None, help="solid checkpoint (.h5) to continue")
    args = parser.parse_args(argv)
    keep_freed_memory()  # the window's whole-plate arrays without fresh pages (coupler.memory)
    case = Path(args.case)
    scene = case_scene(case)
    plate = plate_from_scene(scene)
    solid = Solid.load(args.restart) if args.restart else build_solid(plate, scene["solid"])
    if solid.quasi_static is not None:  # a window that breaks bonds says how it goes
        solid.quasi_static.progress = lambda line: print(f"[solid] {line}", flush=True)
    print(f"[solid] {solid.n_particles} particles, {solid.bonds.n_bonds} bonds, dt = "
          f"{solid.time_step:.4g} s (critical {solid.critical_time_step:.4g} s)", flush=True)
    try:
        longest_window = plate.scaling.time_to_solid(
            scene["coupling"]["window_steps"] * scene["time"]["max_dt"])
        with connect(case, scene["exchange"]) as link:
            return serve(solid, link, longest_window)
    except ProtocolError as exc:
        print(f"[solid] {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
