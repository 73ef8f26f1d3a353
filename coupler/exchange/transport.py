"""Channels that carry protocol frames: a Unix domain socket (default) and file buffers.

The coupler is the listening side. The socket lives in a folder only its owner can enter and is
itself mode 0600. File buffers are for file systems shared between machines: each frame is one
file ``<dir>/<from>_to_<to>.<seq>.frame`` (mode 0600, in a 0700 folder), written as ``.tmp`` and
renamed. Every receive has a timeout; a closed peer, a vanished peer process, a timeout or a
malformed frame raises :class:`~coupler.exchange.protocol.ProtocolError` with a message that
names the peer and the frame. A link refuses a payload longer than it expects
(:attr:`Link.max_payload`) before reading it, so a peer cannot make it allocate without bound.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Self, TypeVar

from coupler.exchange.protocol import (
    HEADER,
    MAGIC,
    MAX_PAYLOAD,
    PROTOCOL_VERSION,
    Kind,
    PeerError,
    ProtocolError,
    decode_header,
    encode_frame,
)

__all__ = ["FileLink", "Link", "SocketLink", "SocketListener"]

T = TypeVar("T")


class Link:
    """One end of a frame link."""

    peer = "peer"
    me = "coupler"
    max_payload = MAX_PAYLOAD
    """The largest payload this end accepts [bytes]; set it from the sizes it expects."""

    def expect(self, kind: Kind, decode: Callable[[bytes], T] | None = None,
               timeout: float | None = None) -> T | bytes:
        """The next frame, which must be ``kind``, decoded by ``decode`` (the payload if None).

        Anything else (another kind, a payload that does not decode) tells the peer we give up
        and raises a :class:`ProtocolError` that names the peer and the frame.
        """
        got, payload = self.receive(timeout)
        if got != kind:
            self.fail(f"expected {kind.name} from the {self.peer}, received {got.name}")
        if decode is None:
            return payload
        try:
            return decode(payload)
        except ProtocolError as exc:
            self.fail(f"{kind.name} from the {self.peer}: {exc}")
        raise AssertionError("unreachable")  # fail() raises

    def send(self, kind: Kind, payload: bytes | list[bytes | memoryview] = b"") -> None:
        """Send one frame; ``payload`` may be a list of buffers (sent without joining)."""
        raise NotImplementedError

    def receive(self, timeout: float | None = None) -> tuple[Kind, bytes]:
        """The next frame; an ERROR frame raises :class:`PeerError` with its message."""
        kind, payload = self._receive(timeout)
        if kind == Kind.ERROR:
            raise PeerError(f"the {self.peer} reported an error: "
                            f"{payload.decode(errors='replace')}")
        return kind, payload

    def _receive(self, timeout: float | None) -> tuple[Kind, bytes]:
        raise NotImplementedError

    def fail(self, message: str) -> None:
        """Tell the peer we give up (if it still listens), then raise."""
        try:
            self.send(Kind.ERROR, f"{self.me}: {message}".encode())
        except (OSError, ProtocolError):
            pass
        raise ProtocolError(message)

    def close(self) -> None:
        pass

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SocketLink(Link):
    """A connected Unix domain socket."""

    def __init__(self, sock: socket.socket, peer: str = "fluid", timeout: float = 600.0,
                 me: str = "coupler") -> None:
        self.sock, self.peer, self.timeout, self.me = sock, peer, timeout, me

    def send(self, kind: Kind, payload: bytes | list[bytes | memoryview] = b"") -> None:
        parts = payload if isinstance(payload, list) else [payload]
        length = sum(memoryview(p).nbytes for p in parts)
        try:
            self.sock.sendall(HEADER.pack(MAGIC, PROTOCOL_VERSION, int(kind), 0, length))
            for part in parts:
                if memoryview(part).nbytes:  # an empty part would write to a closed peer
                    self.sock.sendall(part)
        except OSError as exc:
            raise ProtocolError(f"sending {kind.name} to the {self.peer} failed: the "
                                f"{self.peer} has gone ({exc})") from None

    def _exact(self, n: int, what: str, deadline: float, timeout: float) -> bytes:
        buf = bytearray(n)
        view, got = memoryview(buf), 0
        while got < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ProtocolError(f"no {what} from the {self.peer} within {timeout:g} s")
            self.sock.settimeout(left)
            try:
                count = self.sock.recv_into(view[got:])
            except TimeoutError:
                raise ProtocolError(
                    f"no {what} from the {self.peer} within {timeout:g} s") from None
            except ConnectionResetError:
                raise ProtocolError(f"the {self.peer} has gone (connection reset) while the "
                                    f"{self.me} waited for a {what}") from None
            except OSError as exc:
                raise ProtocolError(f"receiving from the {self.peer} failed: {exc}") from None
            if not count:
                raise ProtocolError(f"the {self.peer} closed the connection while the {self.me} "
                                    f"waited for a {what}")
            got += count
        return bytes(buf) if n <= HEADER.size else buf

    def _receive(self, timeout: float | None) -> tuple[Kind, bytes]:
        timeout = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + timeout
        header = self._exact(HEADER.size, "frame header", deadline, timeout)
        try:
            kind, length = decode_header(header, self.max_payload)
        except ProtocolError as exc:
            self.fail(f"frame from the {self.peer}: {exc}")
        return kind, self._exact(length, f"{kind.name} payload", deadline, timeout) if length else b""

    def close(self) -> None:
        self.sock.close()


class SocketListener:
    """The coupler's listening Unix socket, owner-only.

    Parameters
    ----------
    path
        Socket path; its folder is created with mode 0700 if missing.
    """

    def __init__(self, path: str | Path, timeout: float = 600.0) -> None:
        self.path = Path(path)
        self.timeout = timeout
        self.path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        if len(str(self.path)) > 107:
            raise ValueError(f"socket path {self.path} is longer than 107 characters")
        if self.path.exists():
            self.path.unlink()
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        old = os.umask(0o177)
        try:
            self.sock.bind(str(self.path))
        finally:
            os.umask(old)
        os.chmod(self.path, 0o600)
        self.sock.listen(4)

    def accept(self, peer: str = "fluid", timeout: float | None = None,
               alive: callable | None = None) -> SocketLink:  # type: ignore[valid-type]
        """Wait for the peer to connect; ``alive()`` returning False stops waiting."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        self.sock.settimeout(0.2)
        while True:
            try:
                conn, _ = self.sock.accept()
                break
            except TimeoutError:
                if alive is not None and not alive():
                    raise ProtocolError(f"the {peer} exited before connecting to {self.path}")
                if time.monotonic() > deadline:
                    raise ProtocolError(f"the {peer} did not connect to {self.path} "
                                        f"within {self.timeout:g} s") from None
        conn.settimeout(None)
        for option in (socket.SO_SNDBUF, socket.SO_RCVBUF):
            conn.setsockopt(socket.SOL_SOCKET, option, 8 << 20)
        return SocketLink(conn, peer=peer, timeout=self.timeout)

    def close(self) -> None:
        self.sock.close()
        self.path.unlink(missing_ok=True)


class FileLink(Link):
    """Frames as files in a shared folder.

    Parameters
    ----------
    directory
        The exchange folder (created if missing).
    me, peer
        Names used in the frame file names (``coupler``, ``fluid``).
    """

    def __init__(self, directory: str | Path, me: str = "coupler", peer: str = "fluid",
                 timeout: float = 600.0, poll: float = 1e-3) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True, mode=0o700)
        self.dir.chmod(0o700)  # owner-only, also when the folder was there before
        self.me, self.peer, self.timeout, self.poll = me, peer, timeout, poll
        self.sent = self.received = 0
        _write_private(self.dir / f"{me}.pid", f"{os.getpid()}\n".encode())

    def send(self, kind: Kind, payload: bytes | list[bytes | memoryview] = b"") -> None:
        parts = payload if isinstance(payload, list) else [payload]
        target = self.dir / f"{self.me}_to_{self.peer}.{self.sent}.frame"
        tmp = target.with_suffix(".tmp")
        _write_private(tmp, encode_frame(kind, b"".join(parts)))
        os.replace(tmp, target)
        self.sent += 1

    def _peer_alive(self) -> bool:
        try:
            pid = int((self.dir / f"{self.peer}.pid").read_text().split()[0])
        except (OSError, ValueError, IndexError):
            return True  # not watched: rely on the timeout
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def _receive(self, timeout: float | None) -> tuple[Kind, bytes]:
        timeout = self.timeout if timeout is None else timeout
        source = self.dir / f"{self.peer}_to_{self.me}.{self.received}.frame"
        deadline = time.monotonic() + timeout
        while not source.exists():
            if not self._peer_alive():
                raise ProtocolError(f"the {self.peer} process has gone "
                                    f"({self.dir / (self.peer + '.pid')})")
            if time.monotonic() > deadline:
                raise ProtocolError(f"no frame {source.name} from the {self.peer} within "
                                    f"{timeout:g} s")
            time.sleep(self.poll)
        size = source.stat().st_size
        if size > HEADER.size + self.max_payload:  # refused unread: memory stays bounded
            source.unlink()
            self.fail(f"frame {source.name} from the {self.peer} has {size} bytes, more than "
                      f"the {self.max_payload} payload bytes this receiver expects")
        data = source.read_bytes()
        source.unlink()
        self.received += 1
        try:
            kind, length = decode_header(data[:HEADER.size], self.max_payload)
        except ProtocolError as exc:
            self.fail(f"frame {source.name} from the {self.peer}: {exc}")
        if len(data) != HEADER.size + length:
            self.fail(f"frame {source.name} from the {self.peer} has {len(data) - HEADER.size} "
                      f"payload bytes, its header says {length}")
        return kind, data[HEADER.size:]

    def close(self) -> None:
        (self.dir / f"{self.me}.pid").unlink(missing_ok=True)


def _write_private(path: Path, data: bytes) -> None:
    """Write a file only its owner can read (mode 0600 from its creation on)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(data)
