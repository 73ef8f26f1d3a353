"""Channel statistics (coupler.channel) on synthetic OpenFOAM cases with known answers."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from coupler.channel import (
    KAPPA,
    LOG_LAW_B,
    StatsError,
    compare_with_mkm,
    compute_statistics,
    load_mkm_chan180,
    run_stats,
    select_window,
    wall_gradient,
)
from coupler.cli import main as cli_main

# Round-off tolerance: every synthetic field is written with repr() (exact float64) and the
# operations are a few sums and a two-point fit, so errors are a few ulps of O(1) numbers.
ROUND_OFF = 1e-12


def write_u(path: Path, velocity: np.ndarray) -> None:
    """Write ``velocity`` (n, 3) as an OpenFOAM ASCII volVectorField ``U``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = "\n".join(f"({float(u)!r} {float(v)!r} {float(w)!r})" for u, v, w in velocity)
    path.write_text(
        "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class volVectorField;\n"
        "    object U;\n}\n\ndimensions [0 1 -1 0 0 0 0];\n\n"
        f"internalField nonuniform List<vector>\n{len(velocity)}\n(\n{rows}\n)\n;\n\n"
        "boundaryField\n{\n    bottom { type noSlip; }\n    top { type noSlip; }\n}\n"
    )


class Channel:
    """A fake erosim case: erosim_case.json plus time directories written on demand."""

    def __init__(self, root: Path, nx: int, ny: int, nz: int, reynolds: float) -> None:
        self.root, self.nx, self.ny, self.nz = root, nx, ny, nz
        self.dx = 1.0 / nz
        self.nu = 1.0 / reynolds
        meta = {
            "mesh": {
                "nx": nx,
                "ny": ny,
                "nz": nz,
                "lx": nx * self.dx,
                "ly": ny * self.dx,
                "lz": 1.0,
                "dx": self.dx,
            },
            "reynolds_bulk": reynolds,
            "nu": self.nu,
            "bulk_velocity": 1.0,
            "walls": {"bottom_z": 0.0, "top_z": 1.0},
        }
        root.mkdir(parents=True, exist_ok=True)
        (root / "erosim_case.json").write_text(json.dumps(meta))
        centres = lambda n: (np.arange(n) + 0.5) * self.dx
        # meshgrid in (z, y, x) order so that ravel() gives index i + nx*(j + ny*k).
        z, y, x = np.meshgrid(centres(nz), centres(ny), centres(nx), indexing="ij")
        self.x, self.y, self.z = x.ravel(), y.ravel(), z.ravel()
        self.lx, self.ly = nx * self.dx, ny * self.dx

    def write(self, time: str, u, v=0.0, w=0.0, gradient: float | None = None) -> None:
        shape = self.x.shape
        velocity = np.column_stack([np.broadcast_to(c, shape) for c in (u, v, w)])
        write_u(self.root / time / "U", velocity)
        if gradient is not None:
            props = self.root / time / "uniform" / "momentumSourceProperties"
            props.parent.mkdir(parents=True, exist_ok=True)
            props.write_text(
                f"FoamFile\n{{\n    object momentumSourceProperties;\n}}\n"
                f"gradient        {gradient!r};\n"
            )


def laminar_channel(tmp_path: Path, reynolds: float = 100.0) -> Channel:
    """Times 0 (uniform zero) and 1..4 holding the parabola u = 6 z (1 - z), G = 12/Re."""
    case = Channel(tmp_path / "laminar", nx=4, ny=3, nz=16, reynolds=reynolds)
    (case.root / "0").mkdir()
    (case.root / "0" / "U").write_text(
        "FoamFile\n{\n    format ascii;\n    class volVectorField;\n}\n"
        "internalField uniform (0 0 0);\nboundaryField\n{\n}\n"
    )
    for time in ("1", "2", "3", "4"):
        case.write(time, 6.0 * case.z * (1.0 - case.z), gradient=12.0 / reynolds)
    return case


def test_wall_gradient_is_exact_for_a_parabola() -> None:
    dz = 0.1
    parabola = lambda n: 2.0 * n - 7.0 * n * n  # dU/dn at n = 0 is 2
    assert wall_gradient(dz / 2, 3 * dz / 2, parabola(dz / 2), parabola(3 * dz / 2)) == (
        pytest.approx(2.0, rel=ROUND_OFF)
    )
    u1, u2 = parabola(dz / 2), parabola(3 * dz / 2)
    assert wall_gradient(dz / 2, 3 * dz / 2, u1, u2) == pytest.approx((9 * u1 - u2) / (3 * dz))


def test_laminar_parabola_gives_analytic_wall_stress(tmp_path: Path) -> None:
    reynolds = 100.0
    case = laminar_channel(tmp_path, reynolds)
    stats = compute_statistics(case.root)
    # Default window: the second half of the written times other than 0, i.e. 3 and 4.
    np.testing.assert_array_equal(stats.times, [3.0, 4.0])
    tau_exact = 6.0 / reynolds  # nu dU/dz at z = 0 for U = 6 z (1 - z)
    for wall in stats.walls.values():
        assert wall.tau_w == pytest.approx(tau_exact, rel=ROUND_OFF)
        assert wall.u_tau == pytest.approx(math.sqrt(tau_exact), rel=ROUND_OFF)
        assert wall.re_tau == pytest.approx(math.sqrt(tau_exact) * 0.5 * reynolds, rel=ROUND_OFF)
        # nu U1/d1 with U1 = 6 d1 (1 - d1), d1 = dx/2: the first-order estimate OpenFOAM uses.
        assert wall.tau_w_first_cell == pytest.approx(
            6.0 * (1 - 0.5 * case.dx) / reynolds, rel=ROUND_OFF
        )
        # Momentum balance 2 tau_w = G lz with G = 12/Re, the laminar driving gradient.
        assert wall.tau_w_pressure_gradient == pytest.approx(tau_exact, rel=ROUND_OFF)
        np.testing.assert_allclose(
            wall.u_plus, 6 * wall.distance * (1 - wall.distance) / wall.u_tau, rtol=ROUND_OFF
        )
    assert stats.walls["bottom"].z_plus[0] == pytest.approx(
        0.5 * case.dx * math.sqrt(tau_exact) * reynolds, rel=ROUND_OFF
    )
    assert "uniform/momentumSourceProperties (2 snapshots)" in stats.pressure_gradient_source
    np.testing.assert_allclose(stats.reynolds_stress, 0.0, atol=ROUND_OFF)
    # np.gradient's three-point formulas are exact for a quadratic, wall points included.
    z = stats.z
    np.testing.assert_allclose(
        stats.total_shear_stress, 6.0 * (1 - 2 * z) / reynolds, atol=ROUND_OFF
    )


def test_pressure_gradient_prefers_the_dt_weighted_log(tmp_path: Path) -> None:
    case = laminar_channel(tmp_path)
    steps = [(2.5, 9.0), (3.0, 9.0), (3.5, 1.0), (4.0, 2.0)]
    lines = []
    for time, gradient in steps:
        lines += ["Courant Number mean: 0.1 max: 0.3", "deltaT = 0.5", f"Time = {time:g}", ""]
        # Two correctors per step: the last one is the gradient applied in that step.
        lines += ["Pressure gradient source: uncorrected Ubar = 1, pressure gradient = 99"]
        lines += [f"Pressure gradient source: uncorrected Ubar = 1, pressure gradient = {gradient}"]
        lines += ["ExecutionTime = 1 s  ClockTime = 1 s", ""]
    (case.root / "log.pimpleFoam").write_text("\n".join(lines))
    stats = compute_statistics(case.root)  # window 3..4: steps at 3.5 and 4.0, dt = 0.5 each
    assert stats.pressure_gradient == pytest.approx(1.5, rel=ROUND_OFF)
    assert stats.pressure_gradient_source.startswith("log.pimpleFoam (2 time steps")


def test_reynolds_stresses_of_known_fluctuations(tmp_path: Path) -> None:
    case = Channel(tmp_path / "waves", nx=8, ny=6, nz=8, reynolds=1000.0)
    x, y, z = case.x, case.y, case.z
    sx, cx = np.sin(2 * np.pi * x / case.lx), np.cos(2 * np.pi * x / case.lx)
    cy = np.cos(2 * np.pi * y / case.ly)
    mean = 6 * z * (1 - z)
    a, b, c, d = 0.3 * z, 0.2 * (1 - z), 0.1 + 0 * z, 0.05 * z * z
    v = c * cx
    w = b * sx * cy
    # Two snapshots whose plane means differ by +-d: the time variance adds d^2 to <u'u'>.
    case.write("1", mean + a * sx * cy + d, v, w)
    case.write("2", mean + a * sx * cy - d, v, w)
    stats = compute_statistics(case.root, t_start=1.0, t_end=2.0)
    zc = stats.z
    a, b, c, d = 0.3 * zc, 0.2 * (1 - zc), 0.1, 0.05 * zc * zc
    # Plane means of sin^2, cos^2 over n >= 3 equally spaced points are exactly 1/2 (and of
    # sin*cos, sin, cos exactly 0), so the expected values hold to round-off.
    r = stats.reynolds_stress
    np.testing.assert_allclose(stats.mean_velocity[:, 0], 6 * zc * (1 - zc), atol=ROUND_OFF)
    np.testing.assert_allclose(stats.mean_velocity[:, 1:], 0.0, atol=ROUND_OFF)
    np.testing.assert_allclose(r[:, 0, 0], a * a / 4 + d * d, atol=ROUND_OFF)
    np.testing.assert_allclose(r[:, 1, 1], c * c / 2, atol=ROUND_OFF)
    np.testing.assert_allclose(r[:, 2, 2], b * b / 4, atol=ROUND_OFF)
    np.testing.assert_allclose(r[:, 0, 2], a * b / 4, atol=ROUND_OFF)
    np.testing.assert_allclose(r[:, 0, 1], 0.0, atol=ROUND_OFF)
    np.testing.assert_allclose(r[:, 1, 2], 0.0, atol=ROUND_OFF)
    np.testing.assert_allclose(r, np.swapaxes(r, 1, 2), atol=0.0)
    np.testing.assert_allclose(stats.rms[:, 1], c / math.sqrt(2), rtol=ROUND_OFF)
    np.testing.assert_allclose(stats.reynolds_shear_stress, -a * b / 4, atol=ROUND_OFF)
    # Seen from the top wall the wall-normal velocity points down: -<u'w_n'> = +<u'w'>.
    top = stats.walls["top"]
    np.testing.assert_allclose(
        top.reynolds_shear_stress_plus * top.u_tau**2,
        (a * b / 4)[::-1][: top.distance.size],
        atol=ROUND_OFF,
    )


def log_law_channel(tmp_path: Path, re_tau: float = 180.0, nz: int = 64) -> tuple[Channel, float]:
    """Mean profile u+ = z+ below the crossing with the log law, u+ = ln(z+)/k + B above."""
    u_tau = 0.06
    reynolds = re_tau / (u_tau * 0.5)  # Re = 1/nu with Re_tau = u_tau h / nu, h = 1/2
    case = Channel(tmp_path / "loglaw", nx=3, ny=3, nz=nz, reynolds=reynolds)
    z_cross = 11.0
    for _ in range(50):  # fixed point of z = ln(z)/KAPPA + LOG_LAW_B
        z_cross = math.log(z_cross) / KAPPA + LOG_LAW_B
    distance = np.minimum(case.z, 1.0 - case.z)
    z_plus = distance * u_tau / case.nu
    u_plus = np.where(z_plus < z_cross, z_plus, np.log(z_plus) / KAPPA + LOG_LAW_B)
    case.write("1", u_plus * u_tau)
    return case, u_tau


def test_log_law_profile_round_trips_in_wall_units(tmp_path: Path) -> None:
    case, u_tau = log_law_channel(tmp_path)
    stats = compute_statistics(case.root)
    dx_plus = case.dx * u_tau / case.nu
    assert 1.5 * dx_plus < 11.0  # the first two cells lie in u+ = z+, where the fit is exact
    for wall in (*stats.walls.values(), stats.both_walls):
        assert wall.u_tau == pytest.approx(u_tau, rel=ROUND_OFF)
        assert wall.re_tau == pytest.approx(180.0, rel=ROUND_OFF)
        np.testing.assert_allclose(wall.z_plus, (np.arange(32) + 0.5) * dx_plus, rtol=ROUND_OFF)
        log_region = wall.z_plus > 30
        np.testing.assert_allclose(
            wall.u_plus[log_region],
            np.log(wall.z_plus[log_region]) / KAPPA + LOG_LAW_B,
            rtol=ROUND_OFF,
        )


def test_mkm_comparison_measures_relative_deviation(tmp_path: Path) -> None:
    case, _ = log_law_channel(tmp_path)
    stats = compute_statistics(case.root)
    mkm = load_mkm_chan180()
    assert mkm.u_plus[-1] == pytest.approx(18.301)  # centreline U+ of chan180.means
    mkm_rms = mkm.rms_plus

    def like_mkm(wall, scale_u: float, scale_rms: float):
        rms = np.column_stack([np.interp(wall.z_plus, mkm.z_plus, mkm_rms[:, c]) for c in range(3)])
        return dataclasses.replace(
            wall,
            u_plus=scale_u * np.interp(wall.z_plus, mkm.z_plus, mkm.u_plus),
            rms_plus=scale_rms * rms,
        )

    stats.walls = {
        "bottom": like_mkm(stats.walls["bottom"], 1.0, 1.0),
        "top": like_mkm(stats.walls["top"], 1.03, 1.1),
    }
    stats.both_walls = like_mkm(stats.both_walls, 1.0, 1.0)
    result = compare_with_mkm(stats)
    bottom, top = result["walls"]["bottom"], result["walls"]["top"]
    # Same linear interpolation of the same data: zero up to round-off.
    assert bottom["u_plus_max_rel_dev"] == pytest.approx(0.0, abs=ROUND_OFF)
    assert top["u_plus_max_rel_dev"] == pytest.approx(0.03, rel=1e-9)
    assert bottom["n_points"] == int(np.sum(stats.walls["bottom"].z_plus <= 30))
    assert result["u_plus_max_rel_dev_mean"] == pytest.approx(0.015, rel=1e-9)
    # The log-law channel's G is not recorded: no momentum balance's wall units.
    assert math.isnan(bottom["u_plus_max_rel_dev_balance"])
    # MKM's u_rms+ peak (about 2.6 near z+ = 15) sampled at dx+ = 5.6 and refined by a
    # parabola: the sampling costs at most about 2% (curvature of the peak times dx+^2).
    assert 2.5 < result["reference_u_rms_plus_peak"] < 2.7
    assert 12 < result["reference_z_plus_at_u_rms_peak"] < 18
    assert abs(bottom["u_rms_peak_rel_dev"]) < 0.02
    assert top["u_rms_peak_rel_dev"] == pytest.approx(1.1 * (1 + bottom["u_rms_peak_rel_dev"]) - 1)


def test_run_stats_writes_hdf5_figures_and_summary(tmp_path: Path, capsys) -> None:
    case = laminar_channel(tmp_path)
    summary = run_stats(case.root, t_start=2.0)
    out = case.root / "postProcessing" / "erosim_stats"
    for name in ("stats.h5", "u_plus.png", "rms_plus.png", "shear_stress.png"):
        assert (out / name).stat().st_size > 0
    assert summary["n_snapshots"] == 3 and summary["t_start"] == 2.0 and summary["t_end"] == 4.0
    assert summary["walls"]["bottom"]["tau_w"] == pytest.approx(0.06, rel=ROUND_OFF)
    json.dumps(summary)  # the benchmark writes it to JSON
    printed = capsys.readouterr().out
    assert "bottom" in printed and "Re_tau" in printed and "3 snapshots" in printed
    with h5py.File(out / "stats.h5") as h5:
        assert h5.attrs["n_snapshots"] == 3
        np.testing.assert_array_equal(h5["snapshot_times"][:], [2.0, 3.0, 4.0])
        for name in ("U_mean", "uu", "uw", "u_rms", "total_shear_stress"):
            assert h5["profiles"][name].shape == (16,)
            assert h5["profiles"][name].attrs["units"]
        assert h5["walls/top"].attrs["tau_w"] == pytest.approx(0.06, rel=ROUND_OFF)
        assert h5["walls/bottom/u_plus"].attrs["units"] == "wall units"
        assert "u_plus_max_rel_dev" in h5["comparison/bottom"].attrs


def test_select_window_defaults_to_second_half_without_time_zero() -> None:
    times = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert select_window(times) == [3.0, 4.0, 5.0]
    assert select_window(times, t_start=2.0) == [2.0, 3.0, 4.0, 5.0]
    assert select_window(times, t_end=3.0) == [2.0, 3.0]
    assert select_window(times, t_start=0.0, t_end=1.0) == [0.0, 1.0]
    assert select_window(times, t_start=6.0) == []


def test_clear_errors_for_unusable_cases(tmp_path: Path, capsys) -> None:
    with pytest.raises(StatsError, match="erosim_case.json: not found"):
        compute_statistics(tmp_path)
    case = Channel(tmp_path / "empty", nx=2, ny=2, nz=4, reynolds=10.0)
    (case.root / "processor0" / "1").mkdir(parents=True)
    with pytest.raises(StatsError, match="no time directories.*reconstructPar"):
        compute_statistics(case.root)
    case.write("1", 1.0)
    with pytest.raises(StatsError, match=r"no written time in the window \[5"):
        compute_statistics(case.root, t_start=5.0)
    write_u(case.root / "2" / "U", np.zeros((15, 3)))
    with pytest.raises(StatsError, match="2/U: internalField has 15 values but the mesh has 16"):
        compute_statistics(case.root, t_start=2.0)
    assert cli_main(["stats", str(case.root), "--from", "5"]) == 1
    assert "no written time" in capsys.readouterr().err
    meta = json.loads((case.root / "erosim_case.json").read_text())
    meta["mesh"]["nz"] = 5
    (case.root / "erosim_case.json").write_text(json.dumps(meta))
    with pytest.raises(StatsError, match=r"mesh.nz \* mesh.dx"):
        compute_statistics(case.root)
    del meta["nu"]
    (case.root / "erosim_case.json").write_text(json.dumps(meta))
    with pytest.raises(StatsError, match="missing key 'nu'"):
        compute_statistics(case.root)


def test_pressure_gradient_joins_the_logs_of_continued_runs(tmp_path):
    # Run A (0 -> 3, G = 1), continued from t = 2 by run B (G = 2), whose log is kept when the
    # case is continued again from t = 1 (time directories after 1 removed) by run C (G = 4).
    # The steps that hold: A up to 1, C after it; B's are all superseded.
    import os

    from coupler.channel import mean_pressure_gradient

    def log(path, times, g, mtime):
        path.write_text("".join(f"Time = {t:g}\n\npressure gradient = {g}\n" for t in times))
        os.utime(path, (mtime, mtime))

    log(tmp_path / "log.pimpleFoam.until_2", [0.5, 1.0, 1.5, 2.0, 2.5, 3.0], 1.0, 1000)
    log(tmp_path / "log.pimpleFoam.until_1", [2.5, 3.0], 2.0, 2000)
    log(tmp_path / "log.pimpleFoam", [1.5, 2.0, 2.5], 4.0, 3000)
    # window (0, 2.5]: A's steps 0.5, 1 and C's 1.5, 2, 2.5, each dt = 0.5
    g, source = mean_pressure_gradient(tmp_path, [0.0, 2.5])
    assert g == pytest.approx((2 * 1.0 + 3 * 4.0) / 5, rel=1e-12)
    assert "5 time steps" in source


def test_channel_package_imports_without_matplotlib() -> None:
    # The statistics need no plotting library: the figures' module is imported only to draw.
    import subprocess
    import sys

    code = (
        "import sys, coupler.channel; "
        "sys.exit(any(m.split('.')[0] == 'matplotlib' for m in sys.modules))"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_wall_profile_in_the_units_of_another_wall_stress(tmp_path: Path) -> None:
    from coupler.channel import with_wall_stress

    case = laminar_channel(tmp_path)
    stats = compute_statistics(case.root)
    wall = stats.walls["bottom"]
    rescaled = with_wall_stress(wall, 4.0 * wall.tau_w, stats.geometry, stats.pressure_gradient)
    assert rescaled.tau_w == 4.0 * wall.tau_w
    assert rescaled.u_tau == pytest.approx(2.0 * wall.u_tau, rel=ROUND_OFF)
    assert rescaled.velocity_gradient == wall.velocity_gradient
    np.testing.assert_allclose(rescaled.u_plus, 0.5 * wall.u_plus, rtol=ROUND_OFF)
    np.testing.assert_allclose(rescaled.z_plus, 2.0 * wall.z_plus, rtol=ROUND_OFF)
    assert rescaled.tau_w_first_cell == pytest.approx(wall.tau_w_first_cell, rel=ROUND_OFF)


def test_mkm_comparison_in_the_momentum_balances_wall_units(tmp_path: Path) -> None:
    # A wall whose profile is MKM's in the balance's wall units (u_tau_G = sqrt(G h)) while the
    # wall fit gives a u_tau 11 % higher (the rigid benchmark's ratio): the balance's deviation
    # is zero, the fit's is what u+ scaled by 1/1.11 and z+ by 1.11 makes of MKM.
    case, _ = log_law_channel(tmp_path)
    stats = compute_statistics(case.root)
    mkm = load_mkm_chan180()
    wall = stats.walls["bottom"]
    u_tau_g = wall.u_tau / 1.11
    z_plus_g = wall.z_plus / 1.11
    u_plus_g = np.interp(z_plus_g, mkm.z_plus, mkm.u_plus)
    stats.walls = {name: dataclasses.replace(
        stats.walls[name], u_plus=u_plus_g / 1.11, u_tau_pressure_gradient=u_tau_g)
        for name in ("bottom", "top")}
    stats.both_walls = dataclasses.replace(stats.walls["bottom"], name=stats.both_walls.name)
    result = compare_with_mkm(stats)["walls"]["bottom"]
    assert result["u_plus_max_rel_dev_balance"] == pytest.approx(0.0, abs=1e-9)
    mask = wall.z_plus <= 30
    fit = np.abs(u_plus_g[mask] / 1.11 / np.interp(wall.z_plus[mask], mkm.z_plus, mkm.u_plus)
                 - 1).max()
    assert result["u_plus_max_rel_dev"] == pytest.approx(fit, rel=1e-9)
    assert result["u_plus_max_rel_dev"] > 0.05


def test_the_resolved_walls_gradient_agrees_with_the_channel_correlations() -> None:
    # coupler.channel.reference.resolved_wall_gradient scales MKM's chan180 to a bulk Re as
    # Re_b^0.88 from MKM's own Re_b (the bulk velocity their mean profile integrates to: 2 U_b
    # h / nu = 5600 +- 1 % in their paper); at the plate
    # scenes' Re_b 4500 its Re_tau lies within 1 % of Pope's fit 0.09 Re_b^0.88 (Turbulent
    # Flows, 7.1) and within 3 % of Dean's (1978) C_f = 0.073 Re_b^-1/4, which runs about 2 %
    # high at these Re (182 at MKM's Re_b).
    from coupler.channel.reference import resolved_wall_gradient
    from coupler.immersed_wall.gradient import resolved_wall_statistics

    mkm = resolved_wall_gradient(5600.0)
    anchor = mkm["anchor"]
    assert anchor["reynolds_bulk"] == pytest.approx(5600.0, rel=0.01)
    plates = resolved_wall_gradient(4500.0)
    assert plates["re_tau"] == pytest.approx(plates["pope_fit_re_tau"], rel=0.01)
    assert abs(plates["systematic"]) < 0.02
    dean = math.sqrt(0.073 * 4500.0**-0.25 / 2) * 4500.0 / 2
    assert plates["re_tau"] == pytest.approx(dean, rel=0.03) and plates["re_tau"] < dean
    # as compare's reference: the DNS's G with no statistical error, for a fluid 1 high
    ref = resolved_wall_statistics(4500.0, 1.0)
    assert (ref["mean"], ref["relative_error"], ref["span"]) == (plates["G"], 0.0, None)
    with pytest.raises(StatsError, match="1 high"):
        resolved_wall_statistics(4500.0, 1.25)
