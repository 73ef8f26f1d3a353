"""A solver process seen from the coupler: its link, its launch, the handshake, its end.

The coupler is the listening side of every link. For each peer (the fluid, the solid) it

1. opens the link: a Unix socket it listens on, or a folder of frame files;
2. launches the solver (or, attached, waits for a job script's solver to connect);
3. receives the peer's HELLO and answers with its own;
4. trades frames; a failed receive names the peer and, if the launched solver has exited
   (it is given a few seconds to, once its connection closed), appends the tail of its log and
   the likely cause the tail shows (a file it could not write, the operating system's words:
   "No space left on device", "Read-only file system", ...);
5. closes: asks the solver to end, closes the link, and makes sure the solver has ended.

:class:`Peer` holds this sequence; :class:`~coupler.coupling.fluid.FluidPeer` and
:class:`~coupler.coupling.solid.SolidPeer` say where each link lives, how each solver is
launched and how each is asked to end.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path
from typing import IO, NoReturn, Self

from coupler.exchange.protocol import Hello, Kind, PeerError, ProtocolError
from coupler.exchange.transport import FileLink, Link, SocketListener

__all__ = ["Peer", "likely_cause"]

#: What a solver's log says when it could not write: OpenFOAM's stream error names the file.
_FOAM_WRITE_ERROR = re.compile(r'error in IOstream "([^"]+)"')
#: The operating system's words for a disk that cannot be written, as logs quote them.
_DISK_ERRORS = ("No space left on device", "Read-only file system", "Disk quota exceeded",
                "Permission denied", "Operation not permitted")
#: Seconds a launched solver whose connection closed is given to exit (for its log's tail).
EXIT_GRACE = 5.0


def likely_cause(log_lines: list[str]) -> str | None:
    """The likely cause of a solver's end that its log's last lines show, or None.

    A file OpenFOAM could not write (``FOAM FATAL IO ERROR: error in IOstream "FILE"``), and
    the operating system's words for a disk that cannot be written.
    """
    text = "\n".join(log_lines)
    causes = [f"it could not write {m.group(1)}" for m in _FOAM_WRITE_ERROR.finditer(text)][:1]
    causes += [f'its log says "{words}"' for words in _DISK_ERRORS if words in text][:1]
    return "; ".join(causes) or None


class Peer:
    """One solver process, seen from the coupler.

    Parameters
    ----------
    case
        The coupled case folder.
    exchange
        The scene's ``[exchange]`` settings (transport, address, directory, timeout).
    launch
        Start the solver here; False only attaches (the solver is started by a job script).
    """

    role = "peer"
    """The peer's name on the link (``fluid``, ``solid``)."""
    log_name = "log"
    """The launched solver's log, in the case folder."""
    hint_lines = 10
    """Lines of the log's tail that a failed receive quotes once the solver has exited."""

    def __init__(self, case: str | Path, exchange: dict, launch: bool = True) -> None:
        self.case = Path(case)
        self.exchange = exchange
        self.launch = launch
        self.timeout = float(exchange["timeout"])
        self.proc: subprocess.Popen[bytes] | None = None
        self.link: Link | None = None
        self.hello: Hello | None = None
        self._listener: SocketListener | None = None
        self._log: IO[str] | None = None
        self.max_payload: int | None = None
        """The largest payload expected from the solver [bytes]; larger frames are refused
        unread (None: the protocol's limit)."""

    # -- what each peer says for itself -------------------------------------------------------
    def socket_path(self) -> Path:
        """The Unix socket the coupler listens on for this peer."""
        raise NotImplementedError

    def frame_directory(self) -> Path:
        """The folder of frame files for this peer (file transport)."""
        raise NotImplementedError

    def _launch(self) -> None:
        """Start the solver: set ``proc`` (and ``_log``, the log file it writes to)."""
        raise NotImplementedError

    def _exited(self, code: int, log: Path) -> str:
        """The line that introduces the log's tail of a solver that exited with ``code``."""
        return f"the {self.role} exited ({code}); {log}"

    def request_end(self) -> None:
        """Ask the solver to end (before the link closes); nothing by default."""

    # -- life cycle ---------------------------------------------------------------------------
    def start(self) -> Hello:
        """Open the link, launch the solver, and shake hands; returns the peer's HELLO."""
        self.connect()
        return self.handshake()

    def connect(self) -> Link:
        """Open the link and launch the solver (if launching); wait for it to connect."""
        if self.exchange["transport"] == "socket":
            self._listener = SocketListener(self.socket_path(), self.timeout)
        else:
            self.link = FileLink(self.frame_directory(), me="coupler", peer=self.role,
                                       timeout=self.timeout)
        if self.launch:
            self._launch()
        if self._listener is not None:
            alive = self.alive if self.proc is not None else None
            try:
                self.link = self._listener.accept(peer=self.role, alive=alive)
            except ProtocolError as exc:
                self._raise_with_log(exc)
        assert self.link is not None
        if self.max_payload is not None:
            self.link.max_payload = self.max_payload
        return self.link

    def handshake(self) -> Hello:
        """Receive the peer's HELLO and answer with the coupler's."""
        self.hello = Hello.decode(self.expect(Kind.HELLO))
        assert self.link is not None
        self.link.send(Kind.HELLO, Hello(Hello.ROLE_COUPLER, 1, 0.0, "erosim").encode())
        return self.hello

    def alive(self) -> bool:
        """Whether the launched solver still runs (True when attached)."""
        return self.proc is None or self.proc.poll() is None

    # -- frames -------------------------------------------------------------------------------
    def receive(self, timeout: float | None = None) -> tuple[Kind, bytes]:
        """The next frame; a failure says so with the solver's log tail if it has exited."""
        assert self.link is not None
        try:
            return self.link.receive(timeout)
        except ProtocolError as exc:
            self._raise_with_log(exc)

    def expect(self, kind: Kind) -> bytes:
        """The payload of the next frame, which must be ``kind``; else ERROR to the peer."""
        got, payload = self.receive()
        if got != kind:
            assert self.link is not None
            self.link.fail(f"expected {kind.name} from the {self.role}, received {got.name}")
        return payload

    def log_hint(self) -> str:
        """The tail of the launched solver's log once it has exited, and the likely cause it
        shows; else ''. A solver still running is given :data:`EXIT_GRACE` seconds to exit
        (a closed connection comes a moment before the exit)."""
        log = self.case / self.log_name
        if self.proc is None or not log.exists():
            return ""
        try:
            self.proc.wait(EXIT_GRACE)
        except subprocess.TimeoutExpired:
            return ""
        tail = log.read_text(errors="replace").splitlines()[-self.hint_lines:]
        hint = f"\n{self._exited(self.proc.returncode, log)}:\n" + "\n".join(tail)
        cause = likely_cause(tail)
        return hint + (f"\nlikely cause: the {self.role} ended because {cause}" if cause else "")

    def _raise_with_log(self, exc: ProtocolError) -> NoReturn:
        """Raise ``exc`` with the solver's log tail; an ERROR frame (the solver's own words)
        gets only the likely cause they show."""
        if isinstance(exc, PeerError):
            cause = likely_cause(str(exc).splitlines())
            if cause is None:
                raise exc
            raise type(exc)(f"{exc}\nlikely cause: the {self.role} gave up because {cause}") \
                from None
        hint = self.log_hint()
        if not hint:
            raise exc
        raise type(exc)(f"{exc}{hint}") from None

    # -- the end ------------------------------------------------------------------------------
    def close(self) -> None:
        """Ask the solver to end, close the link, make sure the solver ended; keep files.

        A launched solver that has not ended 10 s after the link closed is killed.
        """
        self.request_end()
        if self.link is not None:
            self.link.close()
        if self.proc is not None:
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._listener is not None:
            self._listener.close()
        if self._log is not None:
            self._log.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
