"""The solid process: the numba peridynamics solver of a coupled case, driven by the coupler.

Run as its own process (``erosim-solid-server CASE`` or ``python -m coupler.coupling.solid_process CASE``),
as a cluster job script would. It builds the plate of the case's scene, connects to the
coupler (socket ``exchange/solid.sock`` or frame files in ``exchange/solid/``), and serves:
LOADS -> advance the window under those loads, answer STATE; SAVE -> write a checkpoint, answer
SAVE; STOP -> answer BYE and exit. An unstable solid answers ERROR with the reason and exits 1.
Everything is SI.
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path

import numpy as np

from coupler.coupling.plate import Plate, plate_from_scene
from coupler.exchange.protocol import Hello, Kind, Loads, ProtocolError, State
from coupler.exchange.transport import Channel, FileChannel, SocketChannel
from coupler.foam.case import case_scene
from peridynamics.build import solid_from
from peridynamics.solid import InstabilityError, Solid

__all__ = ["build_solid", "connect", "main", "serve"]


def build_solid(plate: Plate, scene_solid: dict) -> Solid:
    """The Solid of a plate with the scene's [solid] settings."""
    return solid_from(plate.body, plate.material, scene_solid)


def connect(case: Path, exchange: dict) -> Channel:
    """Connect to the coupler's solid channel, retrying until the exchange timeout."""
    timeout = float(exchange["timeout"])
    if exchange["transport"] == "file":
        return FileChannel(case / exchange["directory"] / "solid", me="solid", peer="coupler",
                           timeout=timeout)
    path = case / Path(exchange["address"]).parent / "solid.sock"
    deadline = time.monotonic() + timeout
    while True:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(str(path))
            return SocketChannel(sock, peer="coupler", timeout=timeout, me="solid")
        except OSError:
            sock.close()
            if time.monotonic() > deadline:
                raise ProtocolError(f"no coupler listening on {path} after {timeout:g} s") \
                    from None
            time.sleep(0.05)


def _state(solid: Solid, substeps: int, intact_before: np.ndarray) -> State:
    bonds = solid.bonds
    broke = np.flatnonzero(intact_before & ~bonds.intact)
    owner = bonds.owner()[broke]
    partner = bonds.partner[broke].astype(np.int64)
    # deformed bond vector: lattice offset (minimum image) plus the relative displacement
    vector = (bonds.bond[broke, :3].astype(float) * solid.material.spacing
              + solid.displacement[partner] - solid.displacement[owner])
    return State(solid.time, substeps, solid.positions, solid.velocity, solid.damage,
                 solid.eroded, np.column_stack([owner, partner]), vector,
                 solid.kinetic_energy(), solid.strain_energy)


def serve(solid: Solid, channel: Channel) -> int:
    """Answer the coupler until STOP; returns the exit code."""
    channel.send(Kind.HELLO, Hello(Hello.ROLE_SOLID, 1, solid.time, "peridynamics").encode())
    kind, _ = channel.receive()
    if kind != Kind.HELLO:
        channel.fail(f"expected HELLO from the coupler, received {kind.name}")
    while True:
        kind, payload = channel.receive()
        if kind == Kind.LOADS:
            loads = Loads.decode(payload)
            if loads.loads.shape != (solid.n_particles, 3):
                channel.fail(f"LOADS for {len(loads.loads)} particles; the solid has "
                             f"{solid.n_particles}")
            intact = solid.bonds.intact.copy()
            try:
                if loads.added_density is not None:
                    solid.set_added_density(loads.added_density)
                solid.set_loads(loads.loads)
                substeps = solid.advance(loads.duration)
            except (InstabilityError, ValueError) as exc:
                channel.fail(f"solid: {exc}")
            channel.send(Kind.STATE, _state(solid, substeps, intact).parts())
        elif kind == Kind.SAVE:
            solid.save(payload.decode())
            channel.send(Kind.SAVE)
        elif kind == Kind.STOP:
            channel.send(Kind.BYE)
            return 0
        else:
            channel.fail(f"the solid does not take {kind.name}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="erosim-solid-server", description=__doc__)
    parser.add_argument("case", help="the coupled case folder (erosim case)")
    parser.add_argument("--restart", default=None, help="solid checkpoint (.h5) to continue")
    args = parser.parse_args(argv)
    case = Path(args.case)
    scene = case_scene(case)
    plate = plate_from_scene(scene)
    solid = Solid.load(args.restart) if args.restart else build_solid(plate, scene["solid"])
    print(f"[solid] {solid.n_particles} particles, {solid.bonds.n_bonds} bonds, dt = "
          f"{solid.time_step:.4g} s (critical {solid.critical_time_step:.4g} s)", flush=True)
    try:
        with connect(case, scene["exchange"]) as channel:
            return serve(solid, channel)
    except ProtocolError as exc:
        print(f"[solid] {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
