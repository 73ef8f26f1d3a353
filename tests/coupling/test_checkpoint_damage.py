"""A damaged or partly written checkpoint is found before any process starts.

The small laminar coupled scene on 2 fluid ranks, checkpoints every 5 windows, run for 10: the
checkpoint of window 10 is then damaged in one file of one process (cut short, zeroed, missing a
part), and the restart must name that file in one line and continue from window 5, the newest
intact one.
"""

from __future__ import annotations

import io
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import SCENES, shipped_raw

from coupler.coupling import CoupledRun
from coupler.coupling.checkpoint import checkpoint_info, latest_checkpoint
from coupler.foam.case import write_case
from coupler.foam.times import time_directory
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam

SCENE = SCENES / "coupled_laminar_shear.toml"


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    raw = shipped_raw(SCENE.name, coupling={"checkpoint_every": 5}, time={"end_time": 5000.0},
                      parallel={"ranks": 2})
    case = tmp_path_factory.mktemp("damage") / "case"
    write_case(scene_from_dict(raw), case, nranks=2)
    CoupledRun(case, nranks=2, stream=None).run(max_windows=12)
    assert latest_checkpoint(case) == 10
    return case


def _fluid(case: Path, where: str = "") -> Path:
    t = checkpoint_info(case, 10)["fluid_time"]
    folder = time_directory(case / where if where else case, t)
    assert folder is not None
    return folder


def _cut(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _zero(path: Path) -> None:
    path.write_bytes(bytes(path.stat().st_size))


def _drop_dataset(path: Path) -> None:
    with h5py.File(path, "r+") as f:
        del f["state/velocity"]


def _drop_array(path: Path) -> None:
    with np.load(path) as data:
        kept = {k: data[k] for k in data.files if k != "seen"}
    np.savez(path, **kept)


DAMAGE = {
    "solid cut short": (lambda c: c / "checkpoints" / "solid_10.h5", _cut),
    "solid zeroed": (lambda c: c / "checkpoints" / "solid_10.h5", _zero),
    "solid missing a dataset": (lambda c: c / "checkpoints" / "solid_10.h5", _drop_dataset),
    "coupler arrays cut short": (lambda c: c / "checkpoints" / "coupler_10.npz", _cut),
    "coupler arrays zeroed": (lambda c: c / "checkpoints" / "coupler_10.npz", _zero),
    "coupler arrays missing one": (lambda c: c / "checkpoints" / "coupler_10.npz", _drop_array),
    "coupler record cut short": (lambda c: c / "checkpoints" / "coupler_10.json", _cut),
    "coupler record empty": (lambda c: c / "checkpoints" / "coupler_10.json",
                             lambda path: path.write_bytes(b"")),
    "fluid field cut short": (lambda c: _fluid(c) / "U", _cut),
    "fluid field zeroed": (lambda c: _fluid(c) / "phi", _zero),
    "fluid old time level missing": (lambda c: _fluid(c) / "U_0", Path.unlink),
    "processor field cut short": (lambda c: _fluid(c, "processor1") / "p", _cut),
    "processor time dictionary missing": (lambda c: _fluid(c, "processor0") / "uniform" / "time",
                                          Path.unlink),
}


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_a_damaged_checkpoint_is_named_and_the_one_before_taken(finished, tmp_path, kind):
    copy = tmp_path / "copy"
    shutil.copytree(finished, copy)
    target, damage = DAMAGE[kind]
    path = target(copy)
    damage(path)
    said: list[str] = []
    assert latest_checkpoint(copy, said.append) == 5
    assert len(said) == 1 and "window 10 is damaged" in said[0], said
    assert str(path) in said[0], said


def test_a_restart_past_a_cut_solid_file_continues_from_the_intact_checkpoint(finished, tmp_path):
    # the case the issue met: the solid's checkpoint of the newest window cut to half its length
    copy = tmp_path / "copy"
    shutil.copytree(finished, copy)
    _cut(copy / "checkpoints" / "solid_10.h5")
    said = io.StringIO()
    run = CoupledRun(copy, nranks=2, restart=True, stream=said)
    assert run.restart_window == 5
    summary = run.run(max_windows=2)
    out = said.getvalue()
    assert "the checkpoint of window 10 is damaged" in out and "solid_10.h5" in out
    assert "restarting from the checkpoint of window 5" in out
    assert summary.windows == 2
    with h5py.File(copy / "history.h5") as h:
        assert h["windows/index"][:].tolist() == list(range(7))


def _ask_for_checkpoint(case: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "coupler.coupling.checkpoint", str(case)],
                          capture_output=True, text=True, check=False)


def test_a_job_script_asks_for_the_solid_file_of_the_latest_intact_checkpoint(finished,
                                                                              tmp_path):
    # workflows/run_coupled.sh starts the solid itself from the file this names
    empty = tmp_path / "empty"
    (empty / "checkpoints").mkdir(parents=True)
    answer = _ask_for_checkpoint(empty)
    assert answer.returncode == 1 and not answer.stdout
    assert "no complete checkpoint" in answer.stderr
    copy = tmp_path / "copy"
    shutil.copytree(finished, copy)
    answer = _ask_for_checkpoint(copy)
    assert answer.returncode == 0 and not answer.stderr, answer.stderr
    assert Path(answer.stdout.strip()) == (copy / "checkpoints" / "solid_10.h5").resolve()
    _cut(copy / "checkpoints" / "coupler_10.json")
    answer = _ask_for_checkpoint(copy)
    assert answer.returncode == 0, answer.stderr
    assert Path(answer.stdout.strip()) == (copy / "checkpoints" / "solid_5.h5").resolve()
    assert "window 10 is damaged" in answer.stderr and "coupler_10.json" in answer.stderr
