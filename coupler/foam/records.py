"""Per-step records of continued runs, joined: the solver logs and the option's force files.

A case continued from a written time t (``startFrom latestTime``) would overwrite what its
earlier run wrote. Instead, each run leaves its record under its own name:

- the solver log of the earlier run is kept as ``log.<app>.until_<t>`` (:func:`keep_earlier_log`);
- the immersed-boundary option writes ``postProcessing/<name>/forces_<t>.dat`` for a run that
  starts at t (``forces.dat`` from t = 0).

The option's record has one row per call with active markers: the columns
:data:`IBM_FORCE_COLUMNS`, then (files written since the option timed its parts) the master
rank's wall clock, :data:`IBM_TIMING_COLUMNS`, and (since protocol 3) the fluid's drag on the
walls under the body, :data:`IBM_BASE_COLUMNS`. :func:`read_ibm_forces` reads the first,
:func:`read_ibm_timings` the second, :func:`read_ibm_base_drag` the third; files without the
later columns stay readable.

:func:`join_continued` is the one rule that puts such pieces together: each piece holds from
its start on, and replaces what earlier pieces hold after that start (a restart from an earlier
checkpoint repeats those steps). Readers built on it: :func:`read_ibm_forces`,
:func:`pressure_gradient_per_step`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from coupler.foam.errors import FoamError
from coupler.foam.times import latest_time, time_slack

__all__ = ["IBM_BASE_COLUMNS", "IBM_FORCE_COLUMNS", "IBM_TIMING_COLUMNS", "KEPT_LOG",
           "join_continued", "keep_earlier_log", "kept_log_path", "pressure_gradient_per_step",
           "pressure_gradient_series", "read_ibm_base_drag", "read_ibm_forces",
           "read_ibm_timings", "solver_logs"]

KEPT_LOG = "log.{app}.until_{time}"  # an earlier run's log, its steps valid up to time

#: the force record's columns: time [T0], the fluid's force on the body per unit density
#: (non-dimensional), the largest no-slip residual |U_l - U_target| [U0], active markers
IBM_FORCE_COLUMNS = ("time", "Fx", "Fy", "Fz", "residual", "active_markers")
#: the timing columns that follow (master rank, wall clock, seconds): ``clock_s``, the start
#: of the call that wrote the row since the option was built (one origin per run: it restarts
#: in a continued run's file); then the seconds spent since the previous row in the
#: predictor (u* without the IBM force), the stencil (positions, lattice check, delta
#: stencils), the multidirect iterations (interpolate/spread, residual), the source (matrix
#: products, reaction), the exchange with the coupler (FORCES out, MARKERS in, at window
#: ends; includes ``wait_s``), waiting for the coupler's frame to begin, and the scatter of
#: the markers to the other ranks (stepTimers.H of the option)
IBM_TIMING_COLUMNS = ("clock_s", "predictor_s", "stencil_s", "iterations_s", "source_s",
                      "exchange_s", "wait_s", "scatter_s")
#: then the viscous drag of the fluid on the option's ``baseWalls`` (the walls under the body)
#: at the step's start, per unit density, tangential (0 without base walls)
IBM_BASE_COLUMNS = ("base_Fx", "base_Fy", "base_Fz")


def join_continued(pieces: Sequence[tuple[float, np.ndarray]]) -> np.ndarray | None:
    """Rows (time first) of run pieces, each given with its start time, joined in start order.

    A piece keeps the earlier rows up to its start (within the time tolerance) and replaces
    those after it. Returns None when no piece holds a row.
    """
    rows = None
    for start, block in sorted(pieces, key=lambda piece: piece[0]):
        if block.size == 0:
            continue
        if rows is None:
            rows = block
        else:
            rows = np.vstack([rows[rows[:, 0] <= start + time_slack(start)], block])
    return rows


def kept_log_path(case_dir: str | Path, app: str, time: float) -> Path:
    """Where :func:`keep_earlier_log` keeps the log of a run continued at ``time``."""
    return Path(case_dir) / KEPT_LOG.format(app=app, time=f"{time:.12g}")


def keep_earlier_log(case_dir: Path, app: str = "pimpleFoam") -> Path | None:
    """Keep ``log.<app>`` of an earlier run before a continued run writes its own.

    A case with written times continues from the latest one, t; the earlier log is renamed
    ``log.<app>.until_<t>`` (its steps up to t stay valid; :func:`solver_logs` lists them).
    Returns the kept log's path, or None when there is nothing to keep (no log, or a start
    from t = 0).
    """
    case_dir = Path(case_dir)
    log = case_dir / f"log.{app}"
    latest = latest_time(case_dir)
    if not log.is_file() or latest <= 0:
        return None
    kept = kept_log_path(case_dir, app, latest)
    log.replace(kept)  # a second attempt from the same time supersedes the first
    return kept


def solver_logs(case_dir: str | Path, app: str = "pimpleFoam") -> list[tuple[float, Path]]:
    """An application's logs in run order, each with the time up to which its steps hold.

    The kept logs of earlier runs (:func:`kept_log_path`) in the order they were last written,
    then ``log.<app>``, the latest run (valid to its end: ``math.inf``).
    """
    case_dir = Path(case_dir)
    prefix = KEPT_LOG.format(app=app, time="")
    kept = []
    for path in case_dir.glob(prefix + "*"):
        try:
            kept.append((path.stat().st_mtime, float(path.name[len(prefix):]), path))
        except ValueError:
            continue
    logs = [(until, path) for _, until, path in sorted(kept)]
    if (case_dir / f"log.{app}").is_file():
        logs.append((math.inf, case_dir / f"log.{app}"))
    return logs


def _ibm_records(case_dir: Path, name: str) -> tuple[Path, list[tuple[float, np.ndarray]]]:
    """The option's record files: (start time, rows) each; FoamError if there is none."""
    folder = Path(case_dir) / "postProcessing" / name
    pieces = []
    for path in folder.glob("forces*.dat"):
        match = re.fullmatch(r"forces(?:_(.+))?\.dat", path.name)
        if match:
            start = float(match.group(1)) if match.group(1) else 0.0
            pieces.append((start, np.loadtxt(path, ndmin=2)))
    if not pieces:
        raise FoamError(f"no forces*.dat in {folder}: was the immersed-boundary option "
                              "loaded?")
    return folder, pieces


def read_ibm_forces(case_dir: Path, name: str = "ibm") -> np.ndarray:
    """The immersed-boundary option's per-step record, joined across continued runs.

    Rows of ``postProcessing/<name>/forces.dat`` (a run from t = 0) and of every
    ``forces_<startTime>.dat`` (a run continued from a written time): the columns
    :data:`IBM_FORCE_COLUMNS` (time, Fx, Fy, Fz: the fluid's force on the body per unit
    density, the marker residual and the active markers). FoamError if there is no record.
    """
    folder, pieces = _ibm_records(case_dir, name)
    width = len(IBM_FORCE_COLUMNS)
    rows = join_continued([(start, block[:, :width]) for start, block in pieces])
    if rows is None:
        raise FoamError(f"{folder}: the forces files hold no rows yet")
    return rows


def _later_columns(case_dir: Path, name: str, start: int, columns: tuple[str, ...],
                   what: str) -> np.ndarray:
    """Rows of time and the record's ``columns`` from column ``start`` on, joined like the
    forces, from the files that have them. FoamError if no file has them."""
    folder, pieces = _ibm_records(case_dir, name)
    width = start + len(columns)
    rows = join_continued([(t0, np.hstack([block[:, :1], block[:, start:width]]))
                           for t0, block in pieces if block.shape[1] >= width])
    if rows is None:
        raise FoamError(f"{folder}: no forces file with the {what} columns "
                        f"{', '.join(columns)} (an option built before them?)")
    return rows


def read_ibm_timings(case_dir: Path, name: str = "ibm") -> np.ndarray:
    """The option's wall-clock record, joined across continued runs like the forces.

    Rows of time followed by :data:`IBM_TIMING_COLUMNS` (the master rank's wall clock, s),
    from the files that have them (those of an option built before it timed its parts are
    left out). FoamError if no file has them.
    """
    return _later_columns(case_dir, name, len(IBM_FORCE_COLUMNS), IBM_TIMING_COLUMNS,
                          "timing")


def read_ibm_base_drag(case_dir: Path, name: str = "ibm") -> np.ndarray:
    """Rows (time, base_Fx, base_Fy, base_Fz) of the option's record, joined like the forces,
    from the files that have :data:`IBM_BASE_COLUMNS`. FoamError if no file has them."""
    return _later_columns(case_dir, name, len(IBM_FORCE_COLUMNS) + len(IBM_TIMING_COLUMNS),
                          IBM_BASE_COLUMNS, "base drag")


_LOG_LINE = re.compile(rb"^Time = (\S+)\s*$|pressure gradient = ([-+0-9.eE]+)", re.MULTILINE)


def _log_pressure_gradient(log: Path) -> np.ndarray:
    """Rows (time, gradient): each solver step of a log with the last gradient printed in it."""
    gradients: dict[float, float] = {}
    time = None
    for match in _LOG_LINE.finditer(log.read_bytes()):
        if match.group(1) is not None:
            try:
                time = float(match.group(1))
            except ValueError:
                time = None
        elif time is not None:
            gradients[time] = float(match.group(2))  # later correctors/restarts override
    return np.array(sorted(gradients.items()), dtype=float).reshape(-1, 2)


def pressure_gradient_per_step(case_dir: str | Path) -> dict[float, float]:
    """Per solver time step the mean pressure gradient of ``meanVelocityForce``, joined over the
    kept logs of earlier runs (each run started where its predecessor's log was cut)."""
    pieces, start = [], -math.inf
    for until, log in solver_logs(case_dir):
        rows = _log_pressure_gradient(log)
        # a log's steps hold up to where it was cut (the next run started there)
        if math.isfinite(until):
            rows = rows[rows[:, 0] <= until + time_slack(until)]
        if math.isfinite(start):  # ... and from where it started
            rows = rows[rows[:, 0] > start + time_slack(start)]
        pieces.append((start, rows))
        start = until
    rows = join_continued(pieces)  # the logs in run order: their starts increase
    if rows is None:
        return {}
    return {float(t): float(g) for t, g in rows}


def pressure_gradient_series(case_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The mean pressure gradient per solver time step: (times, gradients), from the solver's
    logs joined over continued runs (empty arrays when there is no log)."""
    per_step = pressure_gradient_per_step(case_dir)
    times = np.array(sorted(per_step))
    return times, np.array([per_step[t] for t in times])
