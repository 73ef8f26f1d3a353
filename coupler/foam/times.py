"""Time folders of an OpenFOAM case: the one place that names them and compares times.

A case writes its fields into folders named after the time (``0``, ``0.25``, ``12.5``...), with
``timePrecision`` significant digits (the case writer sets 12). Times come back to the coupler
from several sources (folder names, the option's frames, checkpoint JSON written with every
digit, the command line), so two times are "the same" within :data:`TIME_TOLERANCE` relative to
max(1, |t|): far below any time step (1e-6 T0 and up) and far above the 12-digit rounding.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

__all__ = ["FOAM_END_DIVIDER", "TIME_TOLERANCE", "fluid_time_is_whole", "fluid_time_problem",
           "is_time_name", "latest_time", "same_time", "time_directories",
           "time_directory", "time_slack"]

TIME_TOLERANCE = 1e-9
"""Relative tolerance (of max(1, |t|)) within which two times name the same instant."""


def time_slack(t: float) -> float:
    """The absolute tolerance around time ``t``."""
    return TIME_TOLERANCE * max(1.0, abs(t))


def same_time(a: float, b: float) -> bool:
    """Whether ``a`` and ``b`` name the same instant (within :func:`time_slack`)."""
    return abs(a - b) <= time_slack(max(abs(a), abs(b)))


def is_time_name(name: str) -> bool:
    """Whether a folder name is a time (a finite number)."""
    try:
        return math.isfinite(float(name))
    except ValueError:
        return False


def time_directories(case_dir: str | Path) -> list[tuple[float, Path]]:
    """``(time, folder)`` for each time folder of a case root, sorted by time.

    Only the case's own folders count: the ``processor*`` folders of an unreconstructed
    parallel run are not searched (pass one of them to list its times).
    """
    times = []
    for entry in Path(case_dir).iterdir():
        if entry.is_dir() and is_time_name(entry.name):
            times.append((float(entry.name), entry))
    times.sort(key=lambda item: item[0])
    return times


def time_directory(case_dir: str | Path, t: float) -> Path | None:
    """The folder of time ``t`` (within the tolerance), or None."""
    for time, folder in time_directories(case_dir):
        if same_time(time, t):
            return folder
    return None


def latest_time(case_dir: str | Path) -> float:
    """The latest written time of a case root (0 when there is none)."""
    times = time_directories(case_dir)
    return times[-1][0] if times else 0.0


#: The line OpenFOAM closes every file it writes with (ASCII and binary formats alike).
FOAM_END_DIVIDER = b"// " + b"*" * 73 + b" //"


def fluid_time_problem(folder: Path, needed: Iterable[str] = ()) -> str | None:
    """What is wrong with a time folder OpenFOAM wrote, naming the file, or None: a file of
    ``needed`` missing (``name`` or ``name.gz``), or a file not ending with its closing divider
    (a compressed one: empty)."""
    folder = Path(folder)
    for name in needed:
        if not (folder / name).is_file() and not (folder / f"{name}.gz").is_file():
            return f"{folder / name}: missing"
    for path in sorted(folder.rglob("*")):
        if not path.is_file():
            continue
        try:
            size = path.stat().st_size
            if path.suffix == ".gz":
                if size == 0:
                    return f"{path}: empty"
                continue
            with open(path, "rb") as f:
                f.seek(max(0, size - 2 * len(FOAM_END_DIVIDER)))
                if FOAM_END_DIVIDER not in f.read():
                    return f"{path}: cut short (no closing divider)"
        except OSError as exc:
            return f"{path}: unreadable ({exc.strerror or exc})"
    return None


def fluid_time_is_whole(folder: Path) -> bool:
    """Whether every file OpenFOAM wrote into a time folder ends with its closing divider.

    A fluid that meets a full disk stops inside the file it is writing ("FOAM FATAL IO ERROR:
    error in IOstream") and exits, leaving that file cut short and the later ones unwritten.
    Compressed files (``.gz``) are taken whole when they are not empty.
    """
    return fluid_time_problem(folder) is None
