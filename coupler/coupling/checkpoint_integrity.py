"""Whether a checkpoint's files are whole: what a restart checks before any process starts.

A checkpoint is the files of three processes at one window end (:mod:`coupler.coupling.checkpoint`):
the coupler's ``coupler_<w>.json`` (window, fluid time, eroded count) and ``coupler_<w>.npz``
(its state), the solid's ``solid_<w>.h5``, and the fluid's time folder of that fluid time, in
the case and, where a parallel fluid wrote it, in each ``processor*`` folder. Each file is read
through, so that a file cut short, zeroed or missing a part is found here and not by a solver
that dies on it:

- the JSON parses, holds its keys and names its own window;
- the npz holds ``seen`` (every checkpoint's), every array of it reads (the zip's CRC-32
  check), and the per-particle ones have the solid file's particle count;
- the solid file passes :func:`peridynamics.restart.state_file_problem`;
- every file of the fluid's time folder ends with OpenFOAM's closing divider, and the fields a
  restart reads are there (:func:`coupler.foam.times.fluid_time_problem` with
  :func:`fluid_fields_needed`: ``U``, ``p``, ``phi``, ``uniform/time``, and ``U_0``, ``phi_0``
  for a second-order time scheme, whose old time level they are).

Each check returns what is wrong in a few words naming the file, or None.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import h5py
import numpy as np

from peridynamics.restart import state_file_problem

__all__ = ["PER_PARTICLE", "coupler_files_problem", "fluid_fields_needed", "solid_file_problem"]

PER_PARTICLE = ("loads", "added", "moved", "relaxed", "seen")
"""The coupler's arrays with a row per particle (``coupler_<w>.npz``)."""

#: Time schemes that keep a second old time level (written as ``U_0``, ``phi_0``).
_SECOND_ORDER = ("backward", "CrankNicolson")


def fluid_fields_needed(case: Path) -> tuple[str, ...]:
    """The files of a written time the fluid's restart reads: the velocity, pressure and flux,
    the time's own dictionary, and the old time level when ``system/fvSchemes`` asks for a
    second-order time scheme."""
    needed = ("U", "p", "phi", "uniform/time")
    try:
        text = (Path(case) / "system" / "fvSchemes").read_text()
    except OSError:
        return needed
    ddt = re.search(r"ddtSchemes\s*\{([^}]*)\}", text)
    if ddt and any(name in ddt.group(1) for name in _SECOND_ORDER):
        needed += ("U_0", "phi_0")
    return needed


def solid_file_problem(path: Path) -> str | None:
    """What is wrong with the solid's checkpoint file, or None."""
    if not Path(path).is_file():
        return f"{path}: missing"
    problem = state_file_problem(path)
    return None if problem is None else f"{path}: {problem}"


def _particle_count(solid: Path) -> int | None:
    try:
        with h5py.File(solid, "r") as f:
            return int(f["body/lattice_index"].shape[0])
    except (OSError, KeyError, ValueError):
        return None


def coupler_files_problem(info: Path, arrays: Path, window: int, solid: Path) -> str | None:
    """What is wrong with the coupler's JSON and arrays of ``window``, or None (the arrays'
    rows are counted against the particles of the solid file ``solid``)."""
    try:
        record = json.loads(Path(info).read_text())
        if not isinstance(record, dict):
            return f"{info}: not a checkpoint record"
        missing = [k for k in ("window", "fluid_time", "eroded") if k not in record]
        if missing:
            return f"{info}: no {missing[0]}"
        if int(record["window"]) != window:
            return f"{info}: names window {record['window']}"
        float(record["fluid_time"])
    except (OSError, ValueError, TypeError) as exc:
        return f"{info}: unreadable ({exc})"
    if not Path(arrays).is_file():
        return f"{arrays}: missing"
    n = _particle_count(solid)
    try:
        with np.load(arrays) as data:
            if "seen" not in data.files:  # every checkpoint has it (zeros at the start)
                return f"{arrays}: no array seen"
            for key in data.files:
                value = data[key]  # reads the member through: zip checks its CRC-32
                if key in PER_PARTICLE and n is not None and value.shape[:1] != (n,):
                    return f"{arrays}: {key} holds {value.shape[:1]} rows for {n} particles"
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        return f"{arrays}: unreadable ({exc})"
    return None
