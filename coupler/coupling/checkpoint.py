"""Checkpoints of a coupled run: the coupler's state between windows, on disk and back.

Every ``[coupling] checkpoint_every`` windows all three processes write the same window end:

1. the solid writes ``checkpoints/solid_<window>.h5`` (asked with SAVE, answered with SAVE);
2. the coupler writes its state, :class:`CouplerState`, to ``checkpoints/coupler_<window>.npz``;
3. the coupler writes ``checkpoints/coupler_<window>.json`` (window, fluid time, eroded count);
4. the fluid writes its time folder at the same window end by itself.

Each file appears whole (written aside, then renamed) and the JSON comes last, so a coupler
killed while it writes leaves no checkpoint that looks complete and is not. A checkpoint is
complete when its JSON reads, its solid file exists, and the fluid's time folder of its
``fluid_time`` exists: :func:`latest_checkpoint` takes the newest such window.

``python -m coupler.coupling.checkpoint CASE`` prints the solid file of the latest complete
checkpoint (exit status 1 and a message on stderr when there is none), for job scripts that
start the solid process themselves.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupler.foam.times import time_directories, time_directory, time_slack

__all__ = ["CHECKPOINT_FIELDS", "CouplerState", "latest_checkpoint", "main",
           "restore_checkpoint", "set_later_times_aside", "solid_checkpoint",
           "write_checkpoint"]


@dataclass
class CouplerState:
    """What the coupler carries from one window to the next; a checkpoint keeps it."""

    window: int
    """Windows done since the start of the run (the next window's number)."""
    seen: np.ndarray
    """Marker velocity the fluid saw in the last window [m/s] (n, 3)."""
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

    def hold(self, loads: np.ndarray, duration: float, added: np.ndarray | None) -> None:
        """Keep loads for the solid's next window."""
        self.pending_loads, self.pending_duration, self.pending_added = loads, duration, added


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
before it is read)."""


def checkpoint_folder(case: Path) -> Path:
    """The case's ``checkpoints`` folder."""
    return Path(case) / "checkpoints"


def solid_checkpoint(case: Path, window: int) -> Path:
    """The solid's checkpoint file of ``window``."""
    return checkpoint_folder(case) / f"solid_{window}.h5"


def write_checkpoint(case: Path, state: CouplerState, fluid_time: float, eroded: int,
                     save_solid: Callable[[Path], None]) -> None:
    """The solid's file (``save_solid(path)`` returns once it is written), then the coupler's.

    Each file appears whole (written aside, then renamed), the JSON last: a coupler killed while
    it writes leaves no checkpoint that looks complete and is not.
    """
    ck = checkpoint_folder(case)
    ck.mkdir(exist_ok=True)
    save_solid(solid_checkpoint(case, state.window))
    arrays = {key: getattr(state, name) for name, key in CHECKPOINT_FIELDS.items()
              if getattr(state, name) is not None}
    if arrays:
        partial = ck / f"coupler_{state.window}.partial.npz"
        np.savez(partial, **arrays)
        partial.replace(ck / f"coupler_{state.window}.npz")
    partial = ck / f"coupler_{state.window}.json.partial"
    partial.write_text(json.dumps(
        {"window": state.window, "fluid_time": fluid_time, "eroded": eroded}))
    partial.replace(ck / f"coupler_{state.window}.json")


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
    return state


def checkpoint_info(case: Path, window: int) -> dict:
    """The JSON of the checkpoint of ``window``: window, fluid_time, eroded."""
    return json.loads((checkpoint_folder(case) / f"coupler_{window}.json").read_text())


def latest_checkpoint(case: Path) -> int | None:
    """The newest window with a complete checkpoint (coupler, solid and fluid)."""
    case = Path(case)
    best = None
    for path in checkpoint_folder(case).glob("coupler_*.json"):
        w = int(path.stem.split("_")[1])
        try:
            info = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue  # not a complete checkpoint
        if solid_checkpoint(case, w).exists() and time_directory(case, info["fluid_time"]):
            best = w if best is None else max(best, w)
    return best


def set_later_times_aside(case: Path, window: int) -> None:
    """Take the fluid back to the checkpoint of ``window``.

    Time folders written after it move to ``after_checkpoint/<date-time>/`` (kept, never
    deleted); processor folders are removed (the fluid decomposes the checkpoint's time again).
    """
    keep = time_directory(case, checkpoint_info(case, window)["fluid_time"])
    assert keep is not None
    later = [d for t, d in time_directories(case)
             if t > float(keep.name) + time_slack(float(keep.name))]
    if later:
        aside = case / "after_checkpoint" / time.strftime("%Y%m%d-%H%M%S")
        aside.mkdir(parents=True)
        for d in later:
            shutil.move(str(d), aside / d.name)
    for d in case.glob("processor*"):
        shutil.rmtree(d)


def main(argv: list[str] | None = None) -> int:
    """Print the solid file of the latest complete checkpoint of a case; 1 if there is none."""
    parser = argparse.ArgumentParser(
        prog="python -m coupler.coupling.checkpoint",
        description="The solid checkpoint file of a coupled case's latest complete checkpoint.")
    parser.add_argument("case", help="the coupled case folder")
    case = Path(parser.parse_args(argv).case)
    window = latest_checkpoint(case)
    if window is None:
        print(f"{case}: no complete checkpoint (coupler, solid and fluid) in "
              f"{checkpoint_folder(case)}", file=sys.stderr)
        return 1
    print(solid_checkpoint(case, window).resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main())
