"""Running OpenFOAM: the environment, mesh, decomposition, mpirun, log parsing and progress.

The OpenFOAM environment comes from ``workflows/env.sh`` (which repairs Debian's broken
bashrc); it is read once per process by sourcing that script in bash. Every application writes
``log.<app>`` in the case; a solver failure raises :class:`FoamError` with the log's tail, and
an unstable run (NaN or a Courant number far above the requested maximum) is stopped, with a
message saying what to change; everything written before stays on disk.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from time import monotonic
from typing import TextIO

from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

from coupler.foam.errors import FoamError
from coupler.foam.records import keep_earlier_log
from coupler.foam.times import (
    fluid_time_is_whole,
    latest_time,
    same_time,
    time_directories,
    time_slack,
)

__all__ = [
    "FoamError",
    "SolverProgress",
    "foam_environment",
    "project_root",
    "run_application",
    "run_case",
]

PROJECT_ROOT = Path(__file__).resolve().parents[2]


def project_root() -> Path:
    """The erosim checkout (holds workflows/env.sh)."""
    return Path(os.environ.get("EROSIM_ROOT", PROJECT_ROOT))


@lru_cache(maxsize=1)
def foam_environment() -> dict[str, str]:
    """The process environment with OpenFOAM v1912 set up by ``workflows/env.sh``."""
    env_sh = project_root() / "workflows" / "env.sh"
    if not env_sh.is_file():
        raise FoamError(f"{env_sh} not found: is EROSIM_ROOT the erosim checkout?")
    out = subprocess.run(
        ["bash", "-c", f'. "{env_sh}" && env -0'], capture_output=True, check=False
    )
    if out.returncode != 0:
        raise FoamError(
            f"sourcing {env_sh} failed: {out.stderr.decode(errors='replace').strip()}\n"
            "run workflows/setup.sh (or `make setup`) first"
        )
    env = dict(item.split("=", 1) for item in out.stdout.decode().split("\0") if "=" in item)
    if shutil.which("pimpleFoam", path=env.get("PATH")) is None:
        raise FoamError("pimpleFoam not found: install Debian's openfoam (workflows/setup.sh)")
    return env


_RE_TIME = re.compile(r"^Time = ([-+0-9.eE]+)\s*$")
_RE_COURANT = re.compile(r"^Courant Number mean: (\S+) max: (\S+)")
_RE_GRADIENT = re.compile(r"pressure gradient = (\S+)")
_RE_FATAL = re.compile(r"FOAM FATAL|FOAM aborting|Floating point exception \(core dumped\)|^#\d+  Foam::error::printStack", re.MULTILINE)


@dataclass
class SolverProgress:
    """What the solver log has said so far."""

    start_time: float | None = None
    time: float | None = None
    end_time: float | None = None
    steps: int = 0
    courant_max: float = 0.0
    pressure_gradient: float | None = None
    wall_start: float = field(default_factory=monotonic)

    def update(self, line: str) -> None:
        if m := _RE_TIME.match(line):
            self.time = float(m.group(1))
            if self.start_time is None:
                self.start_time = self.time
            self.steps += 1
        elif m := _RE_COURANT.match(line):
            self.courant_max = _float(m.group(2))
        elif m := _RE_GRADIENT.search(line):
            self.pressure_gradient = _float(m.group(1))

    def summary(self) -> str:
        elapsed = monotonic() - self.wall_start
        rate = self.steps / elapsed if elapsed > 0 else 0.0
        text = f"t = {self.time:.5g}" if self.time is not None else "t = ?"
        if self.end_time:
            text += f" / {self.end_time:.5g}"
        text += f"  Co = {self.courant_max:.3f}  steps = {self.steps}  {rate:.1f} steps/s"
        if self.pressure_gradient is not None:
            text += f"  dp/dx = {self.pressure_gradient:.5g}"
        if self.end_time and self.time is not None and self.start_time is not None:
            done = self.time - self.start_time
            left = self.end_time - self.time
            if done > 0:
                text += f"  ETA {_clock(elapsed * left / done)}"
        return text


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def _clock(seconds: float) -> str:
    seconds = int(max(seconds, 0))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


def _tail(path: Path, lines: int = 25) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


def application_command(app: str, nranks: int = 1, args: list[str] | None = None) -> list[str]:
    """The command line of an OpenFOAM application: ``app args`` on one rank, else
    ``mpirun --oversubscribe -np nranks app args -parallel``."""
    cmd = [app, *(args or [])]
    if nranks > 1:
        mpirun = shutil.which("mpirun", path=foam_environment().get("PATH"))
        if mpirun is None:
            raise FoamError("mpirun not found: install openmpi-bin (workflows/setup.sh)")
        cmd = [mpirun, "--oversubscribe", "-np", str(nranks), *cmd, "-parallel"]
    return cmd


def fluid_command(nranks: int = 1) -> list[str]:
    """The fluid solver's command line (pimpleFoam, under mpirun when ``nranks`` > 1)."""
    return application_command("pimpleFoam", nranks)


def run_application(
    app: str,
    case_dir: Path,
    args: list[str] | None = None,
    nranks: int = 1,
    progress: SolverProgress | None = None,
    stream: TextIO | None = sys.stdout,
    report_every: float = 5.0,
    max_courant: float | None = None,
    check: Callable[[SolverProgress], str | None] | None = None,
) -> SolverProgress:
    """Run one OpenFOAM application in ``case_dir``, logging to ``log.<app>``.

    Parameters
    ----------
    app
        Application name (``blockMesh``, ``pimpleFoam``...).
    nranks
        More than 1 runs ``mpirun -np nranks app -parallel``.
    progress
        Parsed state of the log; a solver prints progress lines to ``stream`` every
        ``report_every`` seconds.
    max_courant
        The requested maximum Courant number; a Courant number above 10 times it, or NaN, means
        the run has become unstable and it is stopped.
    check
        Called on each time step with the progress; a returned string stops the run with it.
    """
    env = foam_environment()
    cmd = application_command(app, nranks, args)
    log_path = case_dir / f"log.{app}"
    progress = progress or SolverProgress()
    last_report = monotonic()
    stop_reason = None
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, cwd=case_dir, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1)
        assert proc.stdout is not None
        try:
            for line in proc.stdout:
                log.write(line)
                steps = progress.steps
                progress.update(line)
                if progress.steps == steps:
                    continue
                stop_reason = _instability(progress, max_courant) or (check and check(progress))
                if stop_reason:
                    proc.terminate()
                    break
                now = monotonic()
                if stream is not None and now - last_report >= report_every:
                    print(f"[{app}] {progress.summary()}", file=stream, flush=True)
                    last_report = now
        except KeyboardInterrupt:
            proc.terminate()
            proc.wait()
            raise FoamError(f"{app} interrupted; the log is {log_path}, written times are kept")
        finally:
            rc = proc.wait()
    if stop_reason:
        raise FoamError(f"{app} stopped at t = {progress.time}: {stop_reason}\n"
                        f"log: {log_path}; the times written so far are kept")
    if rc != 0 or _RE_FATAL.search(_tail(log_path, 60)):
        raise FoamError(f"{app} failed (exit code {rc}) in {case_dir}; last lines of {log_path}:\n"
                        f"{_tail(log_path)}")
    if stream is not None and progress.steps:
        print(f"[{app}] done: {progress.summary()}", file=stream, flush=True)
    return progress


def _instability(progress: SolverProgress, max_courant: float | None) -> str | None:
    co = progress.courant_max
    if math.isnan(co) or math.isinf(co):
        return ("the Courant number is NaN: the flow has blown up; lower [time] max_courant "
                "or max_dt")
    if max_courant is not None and co > 10 * max_courant:
        return (f"the Courant number {co:.3g} is over 10 times max_courant = {max_courant}: "
                "the flow is blowing up; lower [time] max_courant or max_dt, or refine the grid")
    return None


def _dict_value(path: Path, key: str) -> object:
    return ParsedParameterFile(str(path))[key]


def _uses_cell_zone(case_dir: Path) -> bool:
    options = ParsedParameterFile(str(case_dir / "constant" / "fvOptions"))
    return any(isinstance(v, dict) and v.get("selectionMode") == "cellZone"
               for v in options.content.values())


def prepare_mesh(case_dir: Path) -> None:
    """blockMesh (and topoSet for the fluid zone above a plate) unless the mesh exists."""
    if not (case_dir / "constant" / "polyMesh" / "faces").exists():
        run_application("blockMesh", case_dir, stream=None)
        if _uses_cell_zone(case_dir):
            run_application("topoSet", case_dir, stream=None)


def prepare_fluid(case_dir: Path, nranks: int = 1) -> None:
    """Everything before the fluid solver starts: the mesh (if missing), the decomposition of the
    latest time (if parallel, after checking the case is split into ``nranks``), and the earlier
    run's log kept (a continued run writes its own).

    The one sequence for every way the fluid is started: :func:`run_case`, the coupled run's
    fluid peer, the case's ``Allrun`` and ``workflows/run_coupled.sh`` (both through
    ``python -m coupler.foam.run prepare``). A restart of a parallel run reconstructs the times
    its processor folders hold first (:func:`finish_fluid`), so that it decomposes the latest.
    """
    case_dir = Path(case_dir)
    prepare_mesh(case_dir)
    if nranks > 1:
        check_subdomains(case_dir, nranks)
        decompose(case_dir, nranks)
    keep_earlier_log(case_dir)


def finish_fluid(case_dir: Path) -> None:
    """Everything after the fluid solver ends (normally or not): the times a parallel run wrote
    into its processor folders reconstructed into the case (:func:`reconstruct_new_times`)."""
    reconstruct_new_times(Path(case_dir))


def decompose(case_dir: Path, nranks: int | None = None) -> None:
    """decomposePar of the latest time, replacing any earlier decomposition, unless the case
    continues from a decomposition that already holds it (:func:`holds_latest_time`).

    A parallel fluid continued from its own processor folders is the same run bit for bit: the
    neighbour values it kept on the processor boundaries are in its files. A new decomposition
    rebuilds them from the reconstructed cells, which the fluid saw one step earlier (before
    the mean-flow correction of its last step); such a continuation is a different run, and
    says so.
    """
    if nranks is not None and holds_latest_time(case_dir, nranks):
        return
    if nranks is not None and latest_time(case_dir) > 0:
        print(f"[erosim] {case_dir}: decomposing t = {latest_time(case_dir):.12g} anew for "
              f"{nranks} ranks: the fluid does not continue bit for bit (the processor "
              "boundaries' neighbour values are rebuilt)", file=sys.stderr)
    for proc_dir in case_dir.glob("processor*"):
        shutil.rmtree(proc_dir)
    run_application("decomposePar", case_dir, ["-force", "-latestTime"], stream=None)


def holds_latest_time(case_dir: Path, nranks: int) -> bool:
    """Whether the case continues from a written time (> 0) that ``processor0`` ..
    ``processor<nranks-1>`` (and no other) hold whole, with no later time: the files the
    parallel fluid wrote itself (or decomposed for it before)."""
    case_dir = Path(case_dir)
    latest = latest_time(case_dir)
    folders = sorted(case_dir.glob("processor*"))
    if latest <= 0 or len(folders) != nranks:
        return False
    for rank in range(nranks):
        times = time_directories(case_dir / f"processor{rank}") \
            if (case_dir / f"processor{rank}").is_dir() else []
        if not times or not same_time(times[-1][0], latest) or \
                not fluid_time_is_whole(times[-1][1]):
            return False
    return True


def check_subdomains(case_dir: Path, nranks: int) -> None:
    """FoamError unless system/decomposeParDict splits the mesh into ``nranks`` parts."""
    subdomains = int(_dict_value(Path(case_dir) / "system" / "decomposeParDict",
                                 "numberOfSubdomains"))
    if subdomains != nranks:
        raise FoamError(f"system/decomposeParDict has numberOfSubdomains {subdomains}, but "
                        f"{nranks} ranks were asked for: write the case with --np {nranks} "
                        f"(erosim case SCENE -o {case_dir} --np {nranks})")


def reconstruct_new_times(case_dir: Path) -> None:
    """reconstructPar -newTimes where processor folders hold times the case lacks.

    Failures are reported as a warning: they must not hide the solver's own error.
    """
    if any(Path(case_dir).glob("processor0/[0-9]*")):
        try:
            run_application("reconstructPar", Path(case_dir), ["-newTimes"], stream=None)
        except FoamError as exc:
            print(f"[erosim] warning: {exc}", file=sys.stderr)


def run_case(case_dir: Path, nranks: int = 1, stream: TextIO | None = sys.stdout,
             report_every: float = 5.0,
             check: Callable[[SolverProgress], str | None] | None = None) -> SolverProgress:
    """Run a fluid-only case: :func:`prepare_fluid`, pimpleFoam, :func:`finish_fluid`.

    The case's dictionaries are used as they are on disk. A case with written times continues
    from the latest one (``startFrom latestTime``).
    """
    case_dir = Path(case_dir)
    control = ParsedParameterFile(str(case_dir / "system" / "controlDict"))
    end_time = float(control["endTime"])
    if latest_time(case_dir) >= end_time - time_slack(end_time):
        if stream is not None:
            print(f"[erosim] {case_dir}: already at endTime = {end_time:g}; raise [time] end_time "
                  "to continue", file=stream)
        return SolverProgress(time=latest_time(case_dir), end_time=end_time)
    max_co = float(control["maxCo"]) if "maxCo" in control else None
    progress = SolverProgress(end_time=end_time)
    prepare_fluid(case_dir, nranks)
    try:
        run_application("pimpleFoam", case_dir, nranks=nranks, progress=progress,
                        stream=stream, report_every=report_every, max_courant=max_co,
                        check=check)
    finally:
        if nranks > 1:
            finish_fluid(case_dir)  # keep what was written even if the solver failed
    return progress



def main(argv: list[str] | None = None) -> int:
    """``python -m coupler.foam.run {prepare,finish,run} CASE [--np N]``: the fluid's start and
    end sequence for shell scripts (the case's Allrun, workflows/run_coupled.sh)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m coupler.foam.run",
                                     description="the fluid's start and end sequence, as erosim runs it")
    parser.add_argument("step", choices=("prepare", "finish", "run"),
                        help="prepare: mesh, decompose, keep the earlier log; finish: "
                             "reconstruct a parallel run's new times; run: all three around "
                             "pimpleFoam, with progress")
    parser.add_argument("case", type=Path, help="the case folder")
    parser.add_argument("--np", type=int, default=1, help="MPI ranks of the fluid (default 1)")
    args = parser.parse_args(argv)
    try:
        if args.step == "prepare":
            prepare_fluid(args.case, args.np)
        elif args.step == "finish":
            finish_fluid(args.case)
        else:
            run_case(args.case, args.np)
    except FoamError as exc:
        print(f"[erosim] error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
