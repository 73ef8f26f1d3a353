"""The fluid process seen from the coupler: pimpleFoam with the immersedBoundaryForce option.

:class:`FluidProcess` starts (or attaches to) pimpleFoam for a case whose option reads its
markers from the coupler, performs the HELLO handshake, and then trades MARKERS for FORCES once
per coupling window. All quantities are the fluid's non-dimensional ones; unit conversion is the
caller's (``coupler.scaling``).
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Self

from coupler.exchange.protocol import Forces, Hello, Kind, Markers, ProtocolError
from coupler.exchange.transport import Channel, FileChannel, SocketListener
from coupler.foam.case import read_case_info
from coupler.foam.records import keep_earlier_log
from coupler.foam.run import (
    FoamError,
    check_subdomains,
    decompose,
    foam_environment,
    prepare_mesh,
    reconstruct_new_times,
)

__all__ = ["FluidFinished", "FluidProcess"]


class FluidFinished(RuntimeError):
    """The fluid ended normally (BYE) before the coupler asked it to stop."""


class FluidProcess:
    """pimpleFoam in coupler mode.

    Parameters
    ----------
    case_dir
        An erosim case with ``[plate] markers = "coupler"``.
    nranks
        MPI ranks (> 1 runs ``mpirun -np nranks pimpleFoam -parallel``; the case must be
        decomposed).
    launch
        Start pimpleFoam here; False only attaches (the solver is launched by a job script).
    """

    def __init__(self, case_dir: str | Path, nranks: int = 1, launch: bool = True) -> None:
        self.case = Path(case_dir)
        info = read_case_info(self.case)
        self.exchange = info["scene"]["exchange"]
        if not info.get("plate") or info["plate"]["markers"] != "coupler":
            raise ValueError(f"{self.case}: the case's plate does not take markers from the "
                             "coupler ([plate] markers = 'coupler')")
        self.nranks = nranks
        self.launch = launch
        self.timeout = float(self.exchange["timeout"])
        self.proc: subprocess.Popen[bytes] | None = None
        self.channel: Channel | None = None
        self.hello: Hello | None = None
        self._listener: SocketListener | None = None
        self._log = None

    # -- life cycle ---------------------------------------------------------------------------
    def start(self) -> Hello:
        """Open the channel, launch pimpleFoam, and shake hands; returns the fluid's HELLO."""
        self.connect()
        return self.handshake()

    def connect(self) -> Channel:
        """Open the channel and launch pimpleFoam (if launching); wait for it to connect."""
        if self.exchange["transport"] == "socket":
            self._listener = SocketListener(self.case / self.exchange["address"], self.timeout)
        else:
            self.channel = FileChannel(self.case / self.exchange["directory"], me="coupler",
                                       peer="fluid", timeout=self.timeout)
        if self.launch:
            self._launch()
        if self._listener is not None:
            self.channel = self._listener.accept(peer="fluid", alive=self.alive)
        assert self.channel is not None
        return self.channel

    def handshake(self) -> Hello:
        """Receive the fluid's HELLO and answer with the coupler's."""
        assert self.channel is not None
        kind, payload = self._receive()
        if kind != Kind.HELLO:
            self.channel.fail(f"expected HELLO from the fluid, received {kind.name}")
        self.hello = Hello.decode(payload)
        self.channel.send(Kind.HELLO, Hello(Hello.ROLE_COUPLER, 1, 0.0, "erosim").encode())
        return self.hello

    def _launch(self) -> None:
        prepare_mesh(self.case)
        if self.nranks > 1:
            check_subdomains(self.case, self.nranks)
            decompose(self.case)
        env = foam_environment()
        cmd = ["pimpleFoam"]
        if self.nranks > 1:
            cmd = ["mpirun", "--oversubscribe", "-np", str(self.nranks), *cmd, "-parallel"]
        keep_earlier_log(self.case)  # a restart keeps the log of the run before it
        self._log = open(self.case / "log.pimpleFoam", "w")  # noqa: SIM115
        self.proc = subprocess.Popen(cmd, cwd=self.case, env=env, stdout=self._log,
                                     stderr=subprocess.STDOUT)

    def alive(self) -> bool:
        """Whether the launched solver still runs (True when attached)."""
        return self.proc is None or self.proc.poll() is None

    def _receive(self) -> tuple[Kind, bytes]:
        assert self.channel is not None
        try:
            return self.channel.receive()
        except ProtocolError as exc:
            raise ProtocolError(f"{exc}{self._log_hint()}") from None

    def _log_hint(self) -> str:
        if self.proc is not None and self.proc.poll() is not None:
            tail = (self.case / "log.pimpleFoam").read_text(errors="replace").splitlines()[-12:]
            return (f"\npimpleFoam exited with code {self.proc.returncode}; last lines of "
                    f"{self.case / 'log.pimpleFoam'}:\n" + "\n".join(tail))
        return ""

    # -- one coupling window ------------------------------------------------------------------
    def send_markers(self, markers: Markers) -> None:
        """Markers for the next window (``markers.window_steps`` fluid steps)."""
        assert self.channel is not None
        self.channel.send(Kind.MARKERS, markers.parts())

    def receive_forces(self) -> Forces:
        """The window-averaged forces of the fluid on the markers."""
        kind, payload = self._receive()
        if kind == Kind.BYE:
            raise FluidFinished("the fluid reached its end time")
        if kind != Kind.FORCES:
            assert self.channel is not None
            self.channel.fail(f"expected FORCES from the fluid, received {kind.name}")
        return Forces.decode(payload)

    def stop(self, wait: float = 120.0) -> int:
        """Ask the fluid to write and end, wait for it, and return its exit code."""
        if self.channel is not None:
            try:
                self.channel.send(Kind.STOP)
                kind, _ = self.channel.receive(timeout=wait)
                while kind == Kind.FORCES:
                    kind, _ = self.channel.receive(timeout=wait)
            except ProtocolError:
                pass
        return self.wait(wait)

    def wait(self, timeout: float = 120.0) -> int:
        if self.proc is None:
            return 0
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise FoamError(f"pimpleFoam did not end within {timeout:g} s; killed") from None

    def close(self) -> None:
        """End everything: the solver (if still running), the channel, the socket."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        if self.channel is not None:
            self.channel.close()
        if self._listener is not None:
            self._listener.close()
        if self._log is not None:
            self._log.close()
        if self.launch and self.nranks > 1:
            reconstruct_new_times(self.case)  # the checkpoints' fields, for --restart and stats

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
