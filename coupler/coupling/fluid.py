"""The fluid process seen from the coupler: pimpleFoam with the immersedBoundaryForce option.

:class:`FluidPeer` starts (or attaches to) pimpleFoam for a case whose option reads its markers
from the coupler, performs the HELLO handshake, and then trades MARKERS for FORCES once per
coupling window. All quantities are the fluid's non-dimensional ones; unit conversion is the
caller's (``coupler.scaling``). The link, the handshake and the end are a
:class:`~coupler.coupling.peers.Peer`'s; the fluid's own part is its launch (the one fluid
start of ``coupler.foam.run``) and its end (STOP, or SIGTERM when the coupler gives up).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from coupler.coupling.peers import Peer
from coupler.exchange.protocol import Forces, Kind, Markers, ProtocolError
from coupler.foam.case_info import read_case_info
from coupler.foam.run import (
    FoamError,
    finish_fluid,
    fluid_command,
    foam_environment,
    prepare_fluid,
)

__all__ = ["FluidFinished", "FluidPeer"]


class FluidFinished(RuntimeError):
    """The fluid ended normally (BYE) before the coupler asked it to stop."""


class FluidPeer(Peer):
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

    role = "fluid"
    log_name = "log.pimpleFoam"
    hint_lines = 12

    def __init__(self, case_dir: str | Path, nranks: int = 1, launch: bool = True) -> None:
        case = Path(case_dir)
        info = read_case_info(case)
        if not info.get("plate") or info["plate"]["markers"] != "coupler":
            raise ValueError(f"{case}: the case's plate does not take markers from the "
                             "coupler ([plate] markers = 'coupler')")
        super().__init__(case, info["scene"]["exchange"], launch)
        self.nranks = nranks

    def socket_path(self) -> Path:
        return self.case / self.exchange["address"]

    def frame_directory(self) -> Path:
        return self.case / self.exchange["directory"]

    def _launch(self) -> None:
        prepare_fluid(self.case, self.nranks)  # mesh, decomposition, the earlier log kept
        cmd = fluid_command(self.nranks)
        self._log = open(self.case / self.log_name, "w")  # noqa: SIM115
        self.proc = subprocess.Popen(cmd, cwd=self.case, env=foam_environment(),
                                     stdout=self._log, stderr=subprocess.STDOUT)

    def _exited(self, code: int, log: Path) -> str:
        return f"pimpleFoam exited with code {code}; last lines of {log}"

    # -- one coupling window ------------------------------------------------------------------
    def send_markers(self, markers: Markers) -> None:
        """Markers for the next window (``markers.window_steps`` fluid steps)."""
        assert self.link is not None
        self.link.send(Kind.MARKERS, markers.parts())

    def receive_forces(self) -> Forces:
        """The window-averaged forces of the fluid on the markers."""
        kind, payload = self.receive()
        if kind == Kind.BYE:
            raise FluidFinished("the fluid reached its end time")
        if kind != Kind.FORCES:
            assert self.link is not None
            self.link.fail(f"expected FORCES from the fluid, received {kind.name}")
        return Forces.decode(payload)

    # -- the end ------------------------------------------------------------------------------
    def stop(self, wait: float = 120.0) -> int:
        """Ask the fluid to write and end, wait for it, and return its exit code."""
        if self.link is not None:
            try:
                self.link.send(Kind.STOP)
                kind, _ = self.link.receive(timeout=wait)
                while kind == Kind.FORCES:
                    kind, _ = self.link.receive(timeout=wait)
            except ProtocolError:
                pass
        return self.wait(wait)

    def wait(self, timeout: float = 120.0) -> int:
        """Wait for the launched solver to end and return its exit code (0 when attached)."""
        if self.proc is None:
            return 0
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise FoamError(f"pimpleFoam did not end within {timeout:g} s; killed") from None

    def request_end(self) -> None:
        """A solver still running when the coupler closes is terminated (10 s, then killed)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    def close(self) -> None:
        """End everything: the solver (if still running), the link, the socket."""
        super().close()
        if self.launch and self.nranks > 1:
            finish_fluid(self.case)  # the checkpoints' fields, for --restart and stats
