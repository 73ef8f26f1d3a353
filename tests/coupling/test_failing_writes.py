"""Writes that fail: a full or read-only disk under a coupled run's history and checkpoints.

The run must stop with one message that says which file could not be written, the operating
system's reason and what to do (free space, or copy the run elsewhere, then ``--restart``);
``history.h5`` must hold whole windows only; the latest complete checkpoint must restart. The
disks are small tmpfs mounts and read-only bind mounts (the tests run as root; they are skipped,
saying why, where mounting is refused). The coupled runs use the small laminar scene
``coupled_laminar_shear.toml`` with the real pimpleFoam, the real solid process and the coupler.
"""

from __future__ import annotations

import errno
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np
import pytest
import tomli_w
from conftest import SCENES, shipped_raw

from coupler.coupling import CoupledRun
from coupler.coupling.checkpoint import (
    FOAM_END_DIVIDER,
    CouplerState,
    WriteFailure,
    latest_checkpoint,
    solid_checkpoint,
    write_checkpoint,
)
from coupler.coupling.history import History
from coupler.foam.case import write_case
from coupler.foam.prepare import apply_restart_changes
from coupler.scene import scene_from_dict
from peridynamics.body import Body
from peridynamics.material import PMBMaterial
from peridynamics.solid import Solid

SCENE = SCENES / "coupled_laminar_shear.toml"
#: Every dataset of a history that gets one row per window.
PER_WINDOW = ["surface_loads", "surface_displacement", "damage", "exposed_particle",
              "exposed_loads"]


def raw_scene(**overrides: dict) -> dict:
    return shipped_raw(SCENE.name, **overrides)


def _mount(*args: str) -> None:
    result = subprocess.run(["mount", *args], capture_output=True, text=True, check=False)
    if result.returncode != 0:
        pytest.skip(f"mount {' '.join(args)} refused ({result.stderr.strip()}): these tests "
                    "need root and a kernel that lets it mount tmpfs and bind mounts")


def _umount(folder: Path) -> None:
    for _ in range(50):  # a solver that still has a file open keeps the mount busy a moment
        if subprocess.run(["umount", str(folder)], capture_output=True,
                          check=False).returncode == 0:
            return
        time.sleep(0.2)
    subprocess.run(["umount", "-l", str(folder)], check=False)


@contextmanager
def small_disk(folder: Path, size: str) -> Iterator[Path]:
    """``folder`` on a tmpfs of ``size`` (mount's spelling: 160k, 2m)."""
    folder.mkdir(parents=True, exist_ok=True)
    _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder))
    try:
        yield folder
    finally:
        _umount(folder)


@contextmanager
def bound_onto_itself(folder: Path) -> Iterator[Path]:
    """``folder`` bind-mounted onto itself, so that :func:`make_read_only` can remount it."""
    folder.mkdir(parents=True, exist_ok=True)
    _mount("--bind", str(folder), str(folder))
    try:
        yield folder
    finally:
        _umount(folder)


def make_read_only(folder: Path) -> None:
    """Remount a bind mount read-only (root ignores mode bits; a read-only mount it cannot)."""
    _mount("-o", "remount,ro,bind", str(folder))


def fill_disk(folder: Path, leave: int) -> None:
    """Fill the file system of ``folder`` with one file, leaving ``leave`` bytes free."""
    free = shutil.disk_usage(folder).free
    with open(folder / "filler", "wb") as f:
        f.write(b"\0" * max(free - leave, 0))


def whole_windows(case: Path) -> int:
    """The history's windows, asserting that every per-window dataset holds all of them."""
    with h5py.File(case / "history.h5", "r") as h:
        lengths = {f"windows/{name}": h["windows"][name].shape[0] for name in h["windows"]}
        lengths |= {name: h[name].shape[0] for name in PER_WINDOW}
        for name in PER_WINDOW:
            h[name][:]  # every chunk reads
        index = h["windows/index"][:]
    assert len(set(lengths.values())) == 1, f"a window written in part: {lengths}"
    assert index.tolist() == list(range(len(index)))
    return len(index)


def restart_on_a_normal_disk(case: Path, copy: Path, end_time: float) -> None:
    """Copy the run to ``copy``, continue it from its latest complete checkpoint to
    ``end_time``, and check that it gets there, continuing the history from the checkpoint."""
    checkpoint = latest_checkpoint(case)
    assert checkpoint is not None, "no complete checkpoint left to restart from"
    shutil.copytree(case, copy, ignore=shutil.ignore_patterns("exchange", "filler"))
    apply_restart_changes(scene_from_dict(raw_scene(time={"end_time": end_time})), copy, 1,
                          say=lambda _: None)
    run = CoupledRun(copy, stream=None, restart=True)
    summary = run.run()
    assert run.restart_window == checkpoint
    assert summary.ended_by == "end time"
    n = whole_windows(copy)
    with h5py.File(copy / "history.h5", "r") as h:
        last, duration = h["windows/time"][-1], h["windows/duration"][-1]
    assert n == checkpoint + summary.windows
    assert last >= end_time - 1.5 * duration  # the fluid's last window ends at the end time


def assert_says_what_failed(message: str, reason: str) -> None:
    """One message: the file, the operating system's words, the checkpoint, what to do."""
    assert reason.lower() in message.lower(), message
    assert "history.h5 keeps" in message and "latest complete checkpoint" in message, message
    assert "--restart" in message and ("Free space" in message or "writable" in message), message


# -- the history and the checkpoint files, without solvers ------------------------------------------
def _history_row(w: int) -> dict:
    return {"index": w, "time": 0.1 * w, "time_s": float(w), "duration": 0.1, "steps": 5,
            "coupled": 1, "force": np.ones(3), "force_n": np.ones(3),
            "solid_load_n": np.ones(3), "eroded": 0, "bonds_broken": 0, "residual": 0.0,
            "timing": np.ones(4)}


def test_a_history_on_a_full_disk_refuses_the_window_and_keeps_the_whole_ones(tmp_path):
    # HDF5 must never meet the full disk itself: on ENOSPC it aborted the process (a corrupted
    # heap) instead of raising. The append raises first and the file keeps whole windows.
    n, n_surface = 2000, 40
    rng = np.random.default_rng(7)
    static = {"arrays": {"reference_positions": (np.zeros((n, 3)), "m", "at rest")},
              "attrs": {"L0": 0.1}, "n_surface": n_surface, "n_particles": n}
    with small_disk(tmp_path / "disk", "1m") as disk:
        history = History(disk / "history.h5", static)
        written = 0
        with pytest.raises(OSError) as failure:
            for w in range(10_000):
                history.append(_history_row(w), rng.random((n_surface, 3)),
                               rng.random((n_surface, 3)), rng.random(n), np.zeros((0, 6)),
                               np.zeros((0, 9)),
                               exposed=(np.arange(n_surface), rng.random((n_surface, 3))))
                written += 1
        history.close()
        assert failure.value.errno == errno.ENOSPC
        assert written > 10  # the disk held some windows before it filled
        assert whole_windows(disk) == written
        with pytest.raises(OSError):  # continuing on the full disk is refused, cleanly too
            History(disk / "history.h5")
        assert whole_windows(disk) == written


def _fluid_time(case: Path, t: float, whole: bool = True) -> None:
    """A fluid time folder with the files a restart reads (``p`` cut short unless ``whole``)."""
    folder = case / f"{t:g}"
    (folder / "uniform").mkdir(parents=True)
    text = b"FoamFile { }\ninternalField uniform 0;\n"
    for name in ("U", "phi", "uniform/time"):
        (folder / name).write_bytes(text + b"\n\n" + FOAM_END_DIVIDER + b"\n")
    (folder / "p").write_bytes(text + (b"\n\n" + FOAM_END_DIVIDER + b"\n" if whole else b"(0 0"))


_SOLID: list[bytes] = []


def _save_solid(path: Path) -> None:
    """A real solid checkpoint (a small periodic block of :data:`N_SOLID` particles)."""
    if not _SOLID:
        material = PMBMaterial(youngs_modulus=1e4, density=1e3, fracture_energy=1.0,
                               spacing=0.01, horizon_ratio=2.0)
        solid = Solid(Body.box((6, 6, 6), 0.01, periodic=(True, True, True)), material)
        solid.save(path)
        _SOLID.append(path.read_bytes())
    path.write_bytes(_SOLID[0])


N_SOLID = 216


def _state(window: int) -> CouplerState:
    state = CouplerState.at_start(N_SOLID)
    state.window = window
    return state


def test_a_checkpoint_whose_files_cannot_be_written_is_not_taken_for_complete(tmp_path):
    with small_disk(tmp_path / "case", "256k") as case:
        for t in (0.5, 1.0):
            _fluid_time(case, t)
        write_checkpoint(case, _state(5), 0.5, 0, _save_solid)
        assert latest_checkpoint(case) == 5
        # an earlier attempt's JSON of window 10 must not pair with this attempt's files
        (case / "checkpoints" / "coupler_10.json").write_text(
            '{"window": 10, "fluid_time": 1.0, "eroded": 0}')

        def solid_fills_the_disk(path: Path) -> None:
            _save_solid(path)
            fill_disk(case, leave=0)

        with pytest.raises(WriteFailure, match="No space left on device") as failure:
            write_checkpoint(case, _state(10), 1.0, 0, solid_fills_the_disk)
        assert failure.value.path == case / "checkpoints" / "coupler_10.npz"
        assert latest_checkpoint(case) == 5
        assert sorted(p.name for p in (case / "checkpoints").iterdir()) == \
            ["coupler_5.json", "coupler_5.npz", "solid_10.h5", "solid_5.h5"]  # nothing partial


def test_a_fluid_time_cut_short_is_not_a_complete_checkpoint(tmp_path):
    # pimpleFoam on a full disk: "FOAM FATAL IO ERROR: error in IOstream", the field it was
    # writing cut short, the rest unwritten.
    _fluid_time(tmp_path, 0.5)
    _fluid_time(tmp_path, 1.0, whole=False)
    for w, t in ((5, 0.5), (10, 1.0)):
        write_checkpoint(tmp_path, _state(w), t, 0, _save_solid)
    assert latest_checkpoint(tmp_path) == 5
    assert solid_checkpoint(tmp_path, 10).exists()


# -- coupled runs ---------------------------------------------------------------------------------
@pytest.mark.openfoam
def test_a_full_checkpoint_disk_stops_the_run_and_the_previous_checkpoint_restarts(tmp_path):
    # A checkpoint takes about 64 KiB here (the solid's file 52 KiB): 160 KiB hold two.
    raw = raw_scene(time={"end_time": 3.0}, coupling={"checkpoint_every": 5})
    case = tmp_path / "case"
    write_case(scene_from_dict(raw), case)
    with small_disk(case / "checkpoints", "160k"):
        started = time.monotonic()
        with pytest.raises(WriteFailure) as failure:
            CoupledRun(case, stream=None).run()
        assert time.monotonic() - started < 120
        message = str(failure.value)
        print(message)
        assert "checkpoints" in str(failure.value.path)
        assert_says_what_failed(message, "No space left on device")
        assert whole_windows(case) >= latest_checkpoint(case) == 10
        restart_on_a_normal_disk(case, tmp_path / "copy", end_time=3.0)


@pytest.mark.openfoam
def test_a_run_whose_disk_fills_stops_with_what_failed_and_restarts_elsewhere(tmp_path):
    # The whole case on a small disk that fills once the first checkpoint is written: whoever
    # writes next (the history, a checkpoint, the fluid's time folder or log) meets it.
    scene = tmp_path / "scene.toml"
    scene.write_text(tomli_w.dumps(raw_scene(time={"end_time": 6.0},
                                             coupling={"checkpoint_every": 5})))
    erosim = Path(sys.executable).parent / "erosim"
    with small_disk(tmp_path / "disk", "2m") as disk:
        case = disk / "case"
        run = subprocess.Popen([str(erosim), "run", str(scene), "-o", str(case)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 90
            while latest_checkpoint(case) is None and time.monotonic() < deadline:
                time.sleep(0.1)
            assert latest_checkpoint(case) is not None, "no checkpoint within 90 s"
            fill_disk(disk, leave=16 << 10)
            _, err = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                run.kill()
                run.communicate()
        print(err)
        assert run.returncode == 1, err
        message = err.strip().split("erosim: ", 1)[1]  # the one message, without a traceback
        assert "Traceback" not in err
        assert any(what in message for what in ("history.h5", "checkpoints", "the fluid",
                                                "the solid"))
        assert_says_what_failed(message, "No space left on device")
        whole_windows(case)
        restart_on_a_normal_disk(case, tmp_path / "copy", end_time=3.0)


@pytest.mark.openfoam
def test_a_read_only_checkpoint_folder_stops_the_run_and_the_previous_checkpoint_restarts(
        tmp_path):
    raw = raw_scene(time={"end_time": 6.0}, coupling={"checkpoint_every": 5})
    case = tmp_path / "case"
    write_case(scene_from_dict(raw), case)
    with bound_onto_itself(case / "checkpoints") as checkpoints:
        failures: list[BaseException] = []

        def read_only_after_the_first_checkpoint() -> None:
            deadline = time.monotonic() + 90
            while latest_checkpoint(case) is None and time.monotonic() < deadline:
                time.sleep(0.05)
            make_read_only(checkpoints)

        watcher = threading.Thread(target=read_only_after_the_first_checkpoint)
        watcher.start()
        try:
            CoupledRun(case, stream=None).run()
        except WriteFailure as exc:
            failures.append(exc)
        watcher.join(timeout=100)
        assert failures, "the run went on although its checkpoints could not be written"
        message = str(failures[0])
        print(message)
        assert "checkpoints" in str(failures[0].path)
        assert_says_what_failed(message, "Read-only file system")
        whole_windows(case)
        restart_on_a_normal_disk(case, tmp_path / "copy", end_time=3.0)
