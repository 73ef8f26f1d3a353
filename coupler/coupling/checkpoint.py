"""Checkpoints of a coupled run: the coupler's state between windows, on disk and back.

Every ``[coupling] checkpoint_every`` windows all three processes write the same window end:

1. the solid writes ``checkpoints/solid_<window>.h5`` (asked with SAVE, answered with SAVE);
2. the coupler writes its state, :class:`CouplerState`, to ``checkpoints/coupler_<window>.npz``;
3. the coupler writes ``checkpoints/coupler_<window>.json`` (window, fluid time, eroded count);
4. the fluid writes its time folder at the same window end by itself.

Each file appears whole (written aside, flushed to disk, then renamed) and the JSON comes last;
the window's JSON of an earlier attempt is removed before anything else is written. So a
coupler killed while it writes, or a write that fails (a full or read-only disk), leaves no
checkpoint that looks complete and is not; a failed write removes what it left aside and raises
:class:`WriteFailure`. A checkpoint is complete when every file of it reads through: its JSON
and arrays, its solid file, and the fluid's time folder of its ``fluid_time`` in the case and in
the processor folders that hold it, with the fields a restart reads (OpenFOAM ends each file
with its closing divider line; a fluid that meets a full disk leaves the file it was writing cut
short and exits; :mod:`coupler.coupling.checkpoint_integrity`). :func:`latest_checkpoint` takes
the newest such window and names each newer one it passes over.

What a restart restores, and how exactly (docs/running.md, "Restart"): the fluid's fields with
their old time level, its time, time step and driving pressure gradient at 17 digits (bit for
bit; a parallel fluid from its own processor folders, on as many ranks); the solid's whole state
(bit for bit); the coupler's state (:class:`CouplerState`) and its instability checks' memory.

A write that fails stops the run with one message (:func:`write_failure_advice`): what could
not be written and why, the latest complete checkpoint, and what to do (free space, or copy the
run folder elsewhere, then ``erosim run SCENE -o DIR --restart``).

``python -m coupler.coupling.checkpoint CASE`` prints the solid file of the latest complete
checkpoint (exit status 1 and a message on stderr when there is none), for job scripts that
start the solid process themselves.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from coupler.coupling.checkpoint_integrity import (
    coupler_files_problem,
    fluid_fields_needed,
    solid_file_problem,
)
from coupler.foam.times import (
    FOAM_END_DIVIDER,
    fluid_time_is_whole,
    fluid_time_problem,
    time_directories,
    time_directory,
    time_slack,
)

__all__ = ["CHECKPOINT_FIELDS", "FOAM_END_DIVIDER", "CouplerState", "WriteFailure",
           "checkpoint_problem", "disk_trouble",
           "fluid_time_is_whole", "latest_checkpoint", "main", "restore_checkpoint",
           "set_later_times_aside", "solid_checkpoint", "write_checkpoint",
           "write_failure_advice"]


class WriteFailure(RuntimeError):
    """A file of the run (history, checkpoint, a solver's output) could not be written.

    Parameters
    ----------
    path
        The file (or folder) that could not be written.
    reason
        Why: the operating system's words ("No space left on device") or the solver's.
    """

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path, self.reason = Path(path), reason
        super().__init__(f"cannot write {self.path}: {reason}")

    @classmethod
    def from_os_error(cls, exc: OSError, path: str | Path) -> WriteFailure:
        """The failure an ``OSError`` met while writing ``path`` describes."""
        reason = exc.strerror or str(exc)
        if exc.errno is not None and exc.errno in errno.errorcode:
            reason = f"{reason} ({errno.errorcode[exc.errno]})"
        return cls(path, reason)


@dataclass
class CouplerState:
    """What the coupler carries from one window to the next; a checkpoint keeps it."""

    window: int
    """Windows done since the start of the run (the next window's number)."""
    seen: np.ndarray
    """Per particle, the marker velocity the fluid saw in the last window [m/s] (n, 3)
    (:meth:`~coupler.coupling.plate.Plate.seen_velocities`)."""
    seen_before: np.ndarray
    """... and in the window before it (set from ``seen`` at each window's start)."""
    pending_loads: np.ndarray | None = None
    """Parallel scheme: the loads b [N/m^3] the solid gets in the next window."""
    pending_duration: float | None = None
    """... for this long [s]."""
    pending_added: np.ndarray | None = None
    """... with this added density [kg/m^3] per particle (None: no added-mass correction)."""
    moved: np.ndarray | None = None
    """Window-mean velocity of the particles over the last solid window [m/s]."""
    relaxed: np.ndarray | None = None
    """The loads last given to the solid [N/m^3] (the load relaxation's previous loads)."""
    checks: dict[str, np.ndarray] | None = None
    """What the instability checks remember (:meth:`~coupler.coupling.checks.WindowChecks.memory`):
    the last time step, the warning given, the growth watch's windows."""

    @classmethod
    def at_start(cls, n_particles: int) -> CouplerState:
        """The state before the first window: nothing seen, nothing pending."""
        return cls(0, np.zeros((n_particles, 3)), np.zeros((n_particles, 3)))

    def pending(self) -> tuple[np.ndarray, float, np.ndarray | None] | None:
        """(loads, duration, added density) waiting for the solid, or None."""
        if self.pending_loads is None:
            return None
        assert self.pending_duration is not None
        return self.pending_loads, self.pending_duration, self.pending_added

    def holding(self, loads: np.ndarray, duration: float,
                added: np.ndarray | None) -> CouplerState:
        """This state keeping ``loads`` for the solid's next window."""
        return replace(self, pending_loads=loads, pending_duration=duration, pending_added=added)


CHECKPOINT_FIELDS = {
    "pending_loads": "loads",
    "pending_duration": "duration",
    "pending_added": "added",
    "moved": "moved",
    "relaxed": "relaxed",
    "seen": "seen",
}
"""The :class:`CouplerState` fields a checkpoint keeps, and their names in ``coupler_<w>.npz``
(None is not written; ``window`` is the file's own number; ``seen_before`` is set from ``seen``
before it is read; ``checks`` is written as one array per entry, named ``checks_<entry>``)."""

CHECKS_PREFIX = "checks_"
"""The prefix of the instability checks' arrays in ``coupler_<w>.npz``."""


def checkpoint_folder(case: Path) -> Path:
    """The case's ``checkpoints`` folder."""
    return Path(case) / "checkpoints"


def solid_checkpoint(case: Path, window: int) -> Path:
    """The solid's checkpoint file of ``window``."""
    return checkpoint_folder(case) / f"solid_{window}.h5"


def _write_whole(target: Path, partial: Path, write: Callable[[object], None]) -> None:
    """``write(file)`` into ``partial``, flush it to disk, rename it to ``target``.

    Raises
    ------
    WriteFailure
        If any of it fails; ``partial`` is removed (``target`` is left as it was).
    """
    try:
        with open(partial, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        partial.replace(target)
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise WriteFailure.from_os_error(exc, target) from None


def write_checkpoint(case: Path, state: CouplerState, fluid_time: float, eroded: int,
                     save_solid: Callable[[Path], None]) -> None:
    """The solid's file (``save_solid(path)`` returns once it is written), then the coupler's.

    The window's JSON of an earlier attempt goes first; each file appears whole (written aside,
    flushed, renamed), the JSON last: a coupler killed while it writes, or a write that fails,
    leaves no checkpoint that looks complete and is not.

    Raises
    ------
    WriteFailure
        If a file cannot be written (``save_solid`` raises it for the solid's).
    """
    ck = checkpoint_folder(case)
    info = ck / f"coupler_{state.window}.json"
    try:
        ck.mkdir(exist_ok=True)
        info.unlink(missing_ok=True)  # an earlier attempt's: never paired with new files
    except OSError as exc:
        raise WriteFailure.from_os_error(exc, ck) from None
    save_solid(solid_checkpoint(case, state.window))
    arrays = {key: getattr(state, name) for name, key in CHECKPOINT_FIELDS.items()
              if getattr(state, name) is not None}
    arrays.update({CHECKS_PREFIX + k: v for k, v in (state.checks or {}).items()})
    if arrays:
        _write_whole(ck / f"coupler_{state.window}.npz",
                     ck / f"coupler_{state.window}.partial.npz",
                     lambda f: np.savez(f, **arrays))
    text = json.dumps({"window": state.window, "fluid_time": fluid_time, "eroded": eroded})
    _write_whole(info, ck / f"coupler_{state.window}.json.partial",
                 lambda f: f.write(text.encode()))


def restore_checkpoint(case: Path, window: int, n_particles: int) -> CouplerState:
    """The coupler's state as the checkpoint of ``window`` kept it."""
    state = CouplerState.at_start(n_particles)
    state.window = window
    arrays = checkpoint_folder(case) / f"coupler_{window}.npz"
    if arrays.exists():
        with np.load(arrays) as data:
            for name, key in CHECKPOINT_FIELDS.items():
                if key in data:
                    value = data[key]
                    setattr(state, name, value.item() if value.ndim == 0 else value)
            checks = {k[len(CHECKS_PREFIX):]: data[k] for k in data.files
                      if k.startswith(CHECKS_PREFIX)}
            state.checks = checks or None
    return state


def checkpoint_info(case: Path, window: int) -> dict:
    """The JSON of the checkpoint of ``window``: window, fluid_time, eroded."""
    return json.loads((checkpoint_folder(case) / f"coupler_{window}.json").read_text())


def checkpoint_problem(case: Path, window: int) -> str | None:
    """What keeps the checkpoint of ``window`` from restarting the run, naming the file, or
    None when every file of it is whole (:mod:`coupler.coupling.checkpoint_integrity`)."""
    case = Path(case)
    ck = checkpoint_folder(case)
    info, solid = ck / f"coupler_{window}.json", solid_checkpoint(case, window)
    problem = coupler_files_problem(info, ck / f"coupler_{window}.npz", window, solid) or \
        solid_file_problem(solid)
    if problem is not None:
        return problem
    fluid_time = float(checkpoint_info(case, window)["fluid_time"])
    fluid = time_directory(case, fluid_time)
    if fluid is None:
        return f"no fluid time folder of t = {fluid_time:.17g} in {case}"
    needed = fluid_fields_needed(case)
    for folder in [fluid, *(d for proc in sorted(case.glob("processor*"))
                            if (d := time_directory(proc, fluid_time)) is not None)]:
        problem = fluid_time_problem(folder, needed)
        if problem is not None:
            return problem
    return None


def latest_checkpoint(case: Path, say: Callable[[str], None] | None = None) -> int | None:
    """The newest window whose checkpoint is whole in all three processes' files
    (:func:`checkpoint_problem`); ``say`` hears a line for each newer one passed over."""
    case = Path(case)
    windows = []
    for path in checkpoint_folder(case).glob("coupler_*.json"):
        number = path.stem.split("_", 1)[1]
        if number.isdigit():
            windows.append(int(number))
    for w in sorted(windows, reverse=True):
        problem = checkpoint_problem(case, w)
        if problem is None:
            return w
        if say is not None:
            say(f"the checkpoint of window {w} is damaged ({problem}); trying the one before")
    return None


def _later_checkpoint_files(case: Path, window: int) -> list[Path]:
    """The files of checkpoints after ``window`` (incomplete ones: ``window`` is the latest
    complete), partial files included."""
    later = []
    for path in checkpoint_folder(case).glob("*_*"):
        number = path.name.split("_", 1)[1].split(".", 1)[0]
        if path.is_file() and number.isdigit() and int(number) > window:
            later.append(path)
    return later


def set_later_times_aside(case: Path, window: int) -> None:
    """Take the fluid back to the checkpoint of ``window``.

    Time folders written after it, in the case and in its ``processor*`` folders, and the files
    of later (incomplete) checkpoints, move to ``after_checkpoint/<date-time>/`` (kept, never
    deleted: a later checkpoint's leftovers must not pair with the files the continued run
    writes). The processor folders themselves stay: their checkpoint time is the one a
    parallel fluid on as many ranks continues from exactly (:func:`coupler.foam.run.decompose`).
    """
    keep = time_directory(case, checkpoint_info(case, window)["fluid_time"])
    assert keep is not None
    last = float(keep.name) + time_slack(float(keep.name))
    later = [(d, Path(d.name)) for t, d in time_directories(case) if t > last]
    for proc in sorted(case.glob("processor*")):
        later += [(d, Path(proc.name) / d.name) for t, d in time_directories(proc) if t > last]
    stale = _later_checkpoint_files(case, window)
    if later or stale:
        aside = case / "after_checkpoint" / time.strftime("%Y%m%d-%H%M%S")
        aside.mkdir(parents=True, exist_ok=True)
        for d, name in later:
            (aside / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(d), aside / name)
        if stale:
            (aside / "checkpoints").mkdir(exist_ok=True)
            for path in stale:
                shutil.move(str(path), aside / "checkpoints" / path.name)


def disk_trouble(folder: Path) -> str | None:
    """What keeps ``folder`` from being written, as the operating system would say it, or None.

    "No space left on device" when its file system has less than 1 MiB free (or no free file
    entries); "Read-only file system" when it is mounted read-only; "Permission denied" when
    the folder cannot be written to (an immutable folder, or another owner's).
    """
    folder = Path(folder)
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        fs = os.statvfs(folder)
    except OSError:
        return None
    if fs.f_flag & os.ST_RDONLY:
        return os.strerror(errno.EROFS)
    free = fs.f_bavail * fs.f_frsize
    if free < 1 << 20 or (fs.f_files and fs.f_favail == 0):
        return f"{os.strerror(errno.ENOSPC)} ({free // 1024} KiB free)"
    if not os.access(folder, os.W_OK):
        return os.strerror(errno.EACCES)
    try:  # root passes access(); an immutable folder (chattr +i) refuses a new file
        probe = folder / f".erosim-write-probe-{os.getpid()}"
        probe.touch()
        probe.unlink()
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def write_failure_advice(case: Path, windows_recorded: int, reason: str = "") -> str:
    """What a run stopped by a failed write leaves, and how to go on.

    Parameters
    ----------
    case
        The run folder.
    windows_recorded
        Whole windows in ``history.h5``.
    reason
        Why the write failed (the advice names what fits it: free space, or a writable disk).
    """
    case = Path(case)
    full = any(words in reason for words in ("No space", "quota", "KiB free"))
    read_only = any(words in reason for words in ("Read-only", "ermission", "not permitted"))
    remedy = ("Free space on that disk" if full and not read_only else
              "Make that folder writable" if read_only and not full else
              "Free space on that disk (or make it writable)")
    window = latest_checkpoint(case)
    if window is None:
        return (f"history.h5 keeps {windows_recorded} whole window(s); there is no complete "
                f"checkpoint yet. {remedy}, or use another -o, and run it again from the start "
                f"(`erosim run SCENE -o {case}`, without --restart)")
    t = checkpoint_info(case, window)["fluid_time"]
    return (f"history.h5 keeps {windows_recorded} whole window(s); the latest complete "
            f"checkpoint is window {window} (t = {t:.6g} T0). {remedy}, or copy the run folder "
            f"to a disk with room; then continue with `erosim run SCENE -o {case} --restart` "
            "(or -o the copy)")


def main(argv: list[str] | None = None) -> int:
    """Print the solid file of the latest complete checkpoint of a case; 1 if there is none."""
    parser = argparse.ArgumentParser(
        prog="python -m coupler.coupling.checkpoint",
        description="The solid checkpoint file of a coupled case's latest complete checkpoint.")
    parser.add_argument("case", help="the coupled case folder")
    case = Path(parser.parse_args(argv).case)
    window = latest_checkpoint(case, say=lambda line: print(f"[erosim] {line}", file=sys.stderr))
    if window is None:
        print(f"{case}: no complete checkpoint (coupler, solid and fluid) in "
              f"{checkpoint_folder(case)}", file=sys.stderr)
        return 1
    print(solid_checkpoint(case, window).resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main())
