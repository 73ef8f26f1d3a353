"""The shell workflow ``workflows/run_coupled.sh``: the coupler, the fluid and the solid started
as three commands (as a cluster job starts them), and its ``--restart``, which goes on from the
latest complete checkpoint as the coupler's Python decides it. The small laminar scene
``coupled_laminar_shear.toml`` with the real pimpleFoam and solid process."""

from __future__ import annotations

import subprocess
from pathlib import Path

import h5py
import pytest
import tomli_w
from conftest import ROOT, SCENES, shipped_raw

from coupler.coupling.checkpoint import latest_checkpoint

pytestmark = pytest.mark.openfoam

SCRIPT = ROOT / "workflows" / "run_coupled.sh"
SCENE = SCENES / "coupled_laminar_shear.toml"
#: Seconds a run of the script may take here (a few seconds on two idle cores).
RUN_LIMIT = 300


def scene_file(folder: Path, name: str, end_time: float) -> Path:
    raw = shipped_raw(SCENE.name, time={"end_time": end_time},
                      coupling={"checkpoint_every": 5})
    path = folder / name
    path.write_text(tomli_w.dumps(raw))
    return path


def run_script(scene: Path, run: Path, *options: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), str(scene), str(run), "1", *options],
                          capture_output=True, text=True, timeout=RUN_LIMIT, check=False)


def test_the_shell_restart_goes_on_from_the_previous_checkpoint_when_the_newest_is_cut_short(
        tmp_path):
    run = tmp_path / "run"
    first = run_script(scene_file(tmp_path, "short.toml", 1.5), run)
    assert first.returncode == 0, first.stderr + (run / "log.coupler").read_text()
    assert latest_checkpoint(run) == 15  # 16 windows reach t = 1.5
    # a coupler killed while it wrote window 15's checkpoint leaves its JSON empty
    (run / "checkpoints" / "coupler_15.json").write_text("")
    assert latest_checkpoint(run) == 10

    later = run_script(scene_file(tmp_path, "longer.toml", 2.5), run, "--restart")
    log = (run / "log.coupler").read_text()
    assert later.returncode == 0, later.stderr + log
    assert "restarting from the checkpoint of window 10" in log
    assert "continuing with the scene's changes: [time] end_time" in log
    assert "(end time)" in log  # the coupler's summary line: it reached the end time
    assert (run / "log.solid").read_text().strip()
    with h5py.File(run / "history.h5") as h:
        index = h["windows/index"][:].tolist()
        last, duration = h["windows/time"][-1], h["windows/duration"][-1]
    assert index == list(range(len(index)))  # cut back to window 10, then continued
    assert last >= 2.5 - 1.5 * duration
    # the checkpoint cut short went aside with the fluid's later times, kept
    assert list((run / "after_checkpoint").glob("*/checkpoints/coupler_15.json"))
    assert latest_checkpoint(run) is not None and latest_checkpoint(run) > 15


def test_the_shell_restart_of_a_run_without_a_complete_checkpoint_fails_saying_so(tmp_path):
    scene = scene_file(tmp_path, "scene.toml", 1.5)
    erosim = ROOT / ".venv" / "bin" / "erosim"
    run = tmp_path / "run"
    subprocess.run([str(erosim), "case", str(scene), "-o", str(run)], check=True,
                   capture_output=True)
    answer = run_script(scene, run, "--restart")
    assert answer.returncode == 1
    assert f"no complete checkpoint in {run} to restart from" in answer.stderr
    assert not (run / "log.coupler").exists()  # nothing was started

    answer = run_script(scene, tmp_path / "nothing", "--restart")
    assert answer.returncode == 1
    assert "holds no coupled run to continue" in answer.stderr
