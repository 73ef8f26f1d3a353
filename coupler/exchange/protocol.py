"""The erosim exchange protocol, version 2: frames and the messages they carry.

The wire format is written down once in ``openfoam_case/src/immersedBoundaryForce/PROTOCOL.md``,
next to its C++ implementation (``couplerLink.C``: frames; ``couplerMessages.C``: payloads);
this module is the Python end. A frame is
a 24-byte little-endian header (magic ``ERSM``, version, kind, reserved, payload length) and its
payload. Transports (socket, file buffers) are in :mod:`coupler.exchange.transport`.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "HEADER",
    "HOLDS_ALL",
    "HOLDS_TANGENTIAL",
    "MAGIC",
    "MAX_PAYLOAD",
    "PROTOCOL_VERSION",
    "Forces",
    "Hello",
    "Kind",
    "Loads",
    "Markers",
    "PeerError",
    "ProtocolError",
    "State",
    "decode_header",
    "encode_frame",
    "write_marker_file",
]

MAGIC = b"ERSM"
PROTOCOL_VERSION = 3  # 2: STATE carries the solid's energies; 3: FORCES the base drag
HEADER = struct.Struct("<4sIIIQ")
MAX_PAYLOAD = 1 << 31
"""The protocol's largest payload [bytes]; a link may expect less (``Link.max_payload``)."""


#: A marker's active flag (PROTOCOL.md): it holds its whole velocity ...
HOLDS_ALL = 1
#: ... or the tangential components only (x, y; the wall-normal z left free)
HOLDS_TANGENTIAL = 2


class Kind(enum.IntEnum):
    """Message kinds (PROTOCOL.md)."""

    HELLO = 1
    MARKERS = 2
    FORCES = 3
    STOP = 4
    ERROR = 5
    BYE = 6
    LOADS = 7
    STATE = 8
    SAVE = 9


class ProtocolError(RuntimeError):
    """A frame that breaks the protocol, a vanished peer, or a timeout."""


class PeerError(ProtocolError):
    """The peer sent an ERROR frame: it is giving up, with this message."""


def encode_frame(kind: Kind, payload: bytes = b"", version: int = PROTOCOL_VERSION) -> bytes:
    """Header plus payload."""
    return HEADER.pack(MAGIC, version, int(kind), 0, len(payload)) + payload


def decode_header(header: bytes, max_payload: int = MAX_PAYLOAD) -> tuple[Kind, int]:
    """Check a 24-byte header; return the kind and the payload length.

    ``max_payload``: the largest payload the receiver expects [bytes]; a longer one is refused
    before it is read (a receiver's memory stays bounded whatever a peer claims).
    """
    if len(header) != HEADER.size:
        raise ProtocolError(f"short frame header: {len(header)} of {HEADER.size} bytes")
    magic, version, kind, _, length = HEADER.unpack(header)
    if magic != MAGIC:
        raise ProtocolError(f"frame without the magic 'ERSM' (got {magic!r}): the peer is not "
                            "an erosim process or the stream is corrupt")
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version mismatch: the peer speaks version {version}, "
                            f"this coupler speaks version {PROTOCOL_VERSION}")
    try:
        kind = Kind(kind)
    except ValueError:
        raise ProtocolError(f"unknown message kind {kind}") from None
    if length > max_payload:
        raise ProtocolError(f"{kind.name} frame announces {length} payload bytes, more than the "
                            f"{max_payload} this receiver expects")
    return kind, length


def _buffer(a: np.ndarray) -> bytes | memoryview:
    """A C-contiguous array's bytes without a copy (empty arrays give b"")."""
    return memoryview(a).cast("B") if a.size else b""


class _Reader:
    def __init__(self, payload: bytes, what: str) -> None:
        # slices of a memoryview: no copy of the payload's arrays before the caller's own
        self.buf, self.pos, self.what = memoryview(payload).cast("B"), 0, what

    def take(self, n: int) -> bytes:
        if n < 0:
            raise ProtocolError(f"{self.what} payload announces a negative array length")
        if self.pos + n > len(self.buf):
            raise ProtocolError(f"{self.what} payload too short: needed {self.pos + n} bytes, "
                                f"got {len(self.buf)}")
        chunk = self.buf[self.pos:self.pos + n]
        self.pos += n
        return chunk

    def ints(self, n: int = 1) -> np.ndarray:
        return np.frombuffer(self.take(4 * n), dtype="<i4")

    def doubles(self, n: int = 1) -> np.ndarray:
        return np.frombuffer(self.take(8 * n), dtype="<f8")

    def end(self) -> None:
        if self.pos != len(self.buf):
            raise ProtocolError(f"{self.what} payload has {len(self.buf)} bytes, expected "
                                f"{self.pos}")


@dataclass
class Hello:
    """HELLO: who the sender is."""

    role: int
    ranks: int
    time: float
    name: str = ""

    ROLE_FLUID, ROLE_SOLID, ROLE_COUPLER = 1, 2, 3

    def encode(self) -> bytes:
        return struct.pack("<iid", self.role, self.ranks, self.time) + self.name.encode()

    @classmethod
    def decode(cls, payload: bytes) -> Hello:
        r = _Reader(payload, "HELLO")
        role, ranks = r.ints(2)
        (time,) = r.doubles()
        return cls(int(role), int(ranks), float(time), payload[r.pos:].decode(errors="replace"))


@dataclass
class Markers:
    """MARKERS: the body's Lagrangian markers for the next window (fluid units)."""

    positions: np.ndarray
    velocities: np.ndarray
    volumes: np.ndarray
    active: np.ndarray = field(default=None)  # type: ignore[assignment]
    window_steps: int = 1
    time: float = 0.0

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype="<f8").reshape(-1, 3)
        n = len(self.positions)
        self.velocities = np.ascontiguousarray(
            np.broadcast_to(self.velocities, (n, 3)), dtype="<f8")
        self.volumes = np.ascontiguousarray(np.broadcast_to(self.volumes, (n,)), dtype="<f8")
        active = np.ones(n) if self.active is None else self.active
        self.active = np.ascontiguousarray(np.broadcast_to(active, (n,)), dtype="<i4")
        if self.window_steps < 1:
            raise ValueError(f"window_steps = {self.window_steps}: expected at least 1")

    def parts(self) -> list[bytes | memoryview]:
        """The payload as buffers, sent back to back without copying the arrays."""
        n = len(self.positions)
        return [struct.pack("<iid", n, self.window_steps, self.time),
                *(_buffer(a) for a in
                  (self.positions, self.velocities, self.volumes, self.active))]

    def encode(self) -> bytes:
        return b"".join(self.parts())

    @classmethod
    def decode(cls, payload: bytes) -> Markers:
        r = _Reader(payload, "MARKERS")
        n, steps = (int(v) for v in r.ints(2))
        (time,) = r.doubles()
        if n < 0:
            raise ProtocolError(f"MARKERS with {n} markers")
        m = cls(r.doubles(3 * n).reshape(n, 3), r.doubles(3 * n).reshape(n, 3), r.doubles(n),
                r.ints(n), window_steps=steps, time=float(time))
        r.end()
        return m


@dataclass
class Forces:
    """FORCES: window-averaged force of the fluid on each marker (per unit fluid density).

    ``base_drag``: the window-mean drag of the fluid on the walls under the body (the
    option's ``baseWalls``, 0 without them); ``total + base_drag`` is the flow's whole drag on
    the lower boundary.
    """

    steps: int
    time: float
    window_duration: float
    total: np.ndarray
    residual: float
    forces: np.ndarray
    final: bool = False
    base_drag: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        base = np.zeros(3) if self.base_drag is None else self.base_drag
        self.base_drag = np.asarray(base, dtype=float).reshape(3)

    def encode(self) -> bytes:
        n = len(self.forces)
        return (struct.pack("<iiiid", n, self.steps, int(self.final), 0, self.time)
                + struct.pack("<d", self.window_duration)
                + np.asarray(self.total, dtype="<f8").tobytes()
                + struct.pack("<d", self.residual)
                + np.asarray(self.base_drag, dtype="<f8").tobytes()
                + np.ascontiguousarray(self.forces, dtype="<f8").tobytes())

    @staticmethod
    def payload_bytes(n: int) -> int:
        """The payload of a FORCES frame for ``n`` markers [bytes]."""
        return 88 + 24 * n

    @classmethod
    def decode(cls, payload: bytes) -> Forces:
        r = _Reader(payload, "FORCES")
        n, steps, final, _ = (int(v) for v in r.ints(4))
        time, duration = (float(v) for v in r.doubles(2))
        total = r.doubles(3).copy()
        (residual,) = r.doubles()
        base_drag = r.doubles(3).copy()
        forces = r.doubles(3 * n).reshape(n, 3).copy()
        r.end()
        return cls(steps, time, duration, total, float(residual), forces, bool(final),
                   base_drag)


@dataclass
class Loads:
    """LOADS (coupler -> solid): advance by ``duration`` [s] under loads [N/m^3] per particle.

    ``added_density`` (optional, [kg/m^3] per particle) is the added mass the solid gives each
    particle for this window (``Solid.set_added_density``); absent: unchanged.
    """

    duration: float
    loads: np.ndarray
    added_density: np.ndarray | None = None

    def parts(self) -> list[bytes | memoryview]:
        loads = np.ascontiguousarray(self.loads, dtype="<f8").reshape(-1, 3)
        added = self.added_density is not None
        out = [struct.pack("<iid", len(loads), int(added), self.duration), _buffer(loads)]
        if added:
            rho_a = np.ascontiguousarray(self.added_density, dtype="<f8").reshape(-1)
            if len(rho_a) != len(loads):
                raise ValueError(f"added_density has {len(rho_a)} values for {len(loads)} "
                                 "particles")
            out.append(_buffer(rho_a))
        return out

    def encode(self) -> bytes:
        return b"".join(self.parts())

    @classmethod
    def decode(cls, payload: bytes) -> Loads:
        r = _Reader(payload, "LOADS")
        n, added = (int(v) for v in r.ints(2))
        if added not in (0, 1):
            raise ProtocolError(f"LOADS payload: has_added = {added}, expected 0 or 1")
        (duration,) = r.doubles()
        loads = r.doubles(3 * n).reshape(n, 3).copy()
        rho_a = r.doubles(n).copy() if added else None
        r.end()
        return cls(float(duration), loads, rho_a)


@dataclass
class State:
    """STATE (solid -> coupler): the solid after a window, SI units.

    ``broken`` holds the bonds that broke in the window as (i, j) particle pairs and
    ``broken_vector`` their deformed bond vectors x_j - x_i at the end of the window [m];
    ``kinetic_energy`` and ``strain_energy`` [J] are the solid's at the end of the window (its
    free particles' and its intact bonds').
    """

    time: float
    substeps: int
    positions: np.ndarray
    velocities: np.ndarray
    damage: np.ndarray
    eroded: np.ndarray
    broken: np.ndarray
    broken_vector: np.ndarray
    kinetic_energy: float = 0.0
    strain_energy: float = 0.0

    def parts(self) -> list[bytes | memoryview]:
        n, nb = len(self.positions), len(self.broken)
        arrays = [np.ascontiguousarray(self.positions, dtype="<f8"),
                  np.ascontiguousarray(self.velocities, dtype="<f8"),
                  np.ascontiguousarray(self.damage, dtype="<f8"),
                  np.ascontiguousarray(self.eroded, dtype="<i4"),
                  np.ascontiguousarray(self.broken, dtype="<i4").reshape(nb, 2),
                  np.ascontiguousarray(self.broken_vector, dtype="<f8").reshape(nb, 3)]
        return [struct.pack("<iiid", n, self.substeps, nb, self.time),
                *(_buffer(a) for a in arrays),
                struct.pack("<dd", self.kinetic_energy, self.strain_energy)]

    def encode(self) -> bytes:
        return b"".join(self.parts())

    @staticmethod
    def payload_bytes(n: int, broken: int) -> int:
        """The payload of a STATE frame for ``n`` particles and ``broken`` bonds [bytes]."""
        return 36 + 60 * n + 32 * broken

    @classmethod
    def decode(cls, payload: bytes) -> State:
        r = _Reader(payload, "STATE")
        n, substeps, nb = (int(v) for v in r.ints(3))
        (time,) = r.doubles()
        state = cls(float(time), substeps, r.doubles(3 * n).reshape(n, 3).copy(),
                    r.doubles(3 * n).reshape(n, 3).copy(), r.doubles(n).copy(),
                    r.ints(n).astype(bool), r.ints(2 * nb).reshape(nb, 2).copy(),
                    r.doubles(3 * nb).reshape(nb, 3).copy())
        state.kinetic_energy, state.strain_energy = (float(v) for v in r.doubles(2))
        r.end()
        return state


def write_marker_file(path: str | Path, markers: Markers) -> None:
    """Write markers as a MARKERS payload: the fvOption's ``markerFile`` (static bodies)."""
    Path(path).write_bytes(markers.encode())
