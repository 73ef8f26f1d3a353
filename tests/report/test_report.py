"""The run report (coupler.report) on synthetic inputs with known answers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from coupler import thesis
from coupler.channel import KAPPA, LOG_LAW_B, wall_gradient
from coupler.cli import main as cli_main
from coupler.coupling.history import History
from coupler.report.data import open_run
from coupler.report.erosion import (
    find_even_region,
    parse_region,
    sector_grid,
    sector_heights,
)
from coupler.report.flow import wall_units
from coupler.report.loads import empirical_cdf, pdf
from coupler.report.page import JSON_NAME, MARKDOWN_NAME, make_report
from coupler.scene import scene_from_dict

# the thesis's law (5.11)
THESIS_TAU_C, THESIS_K_D = thesis.TAU_C[0], thesis.K_D[0]

# Round-off: the synthetic answers are exact in real arithmetic; a few float64 operations on
# O(1) numbers.
ROUND_OFF = 1e-12


# ----------------------------------------------------------------------------- loads

def test_pdf_integrates_to_one_and_cdf_ends_at_one():
    rng = np.random.default_rng(3)
    samples = rng.normal(1.2, 0.7, 5000)
    bins = np.linspace(samples.min(), samples.max(), 61)
    x, density = pdf(samples, bins)
    assert np.sum(density * np.diff(bins)) == pytest.approx(1.0, abs=ROUND_OFF)
    # the PDF's mean is the sample mean within half a bin
    assert np.sum(x * density * np.diff(bins)) == pytest.approx(samples.mean(),
                                                                 abs=0.5 * np.diff(bins)[0])
    xs, f = empirical_cdf(samples)
    assert np.all(np.diff(xs) >= 0) and f[-1] == 1.0 and f[0] == pytest.approx(1 / 5000)


# ------------------------------------------------------------------------------ flow

def test_wall_units_of_a_laminar_profile():
    # plane Poiseuille u = G/(2 nu) z (2h - z): tau_w = G h, u+ = z+ - z+^2 / (2 h+)
    nu, h, g = 1e-3, 0.5, 4e-3
    z = (np.arange(20) + 0.5) * (h / 20)
    u = g / (2 * nu) * z * (2 * h - z)
    tau_w = nu * wall_gradient(z[0], z[1], u[0], u[1])  # exact for a parabola
    assert tau_w == pytest.approx(g * h, rel=1e-12)
    z_plus, u_plus = wall_units(z, u, tau_w, nu)
    h_plus = h * math.sqrt(g * h) / nu
    np.testing.assert_allclose(u_plus, z_plus - z_plus**2 / (2 * h_plus), rtol=1e-11)


def test_wall_units_of_a_log_law_profile():
    nu, u_tau = 2e-4, 0.07
    z = np.geomspace(30, 180, 12) * nu / u_tau
    u = u_tau * (np.log(z * u_tau / nu) / KAPPA + LOG_LAW_B)
    z_plus, u_plus = wall_units(z, u, u_tau**2, nu)
    np.testing.assert_allclose(z_plus, np.geomspace(30, 180, 12), rtol=1e-12)
    np.testing.assert_allclose(u_plus, np.log(z_plus) / KAPPA + LOG_LAW_B, rtol=1e-12)


# --------------------------------------------------------------- a synthetic coupled run

NX, NY, NZ = 8, 4, 10  # fluid cells; dx = 0.125: plate of 2 layers (0.25), channel 1.0
LAYERS, ANCHORED = 2, 2


def _scene() -> dict:
    raw = {
        "scene": {"name": "synthetic"},
        "domain": {"lx": 1.0, "ly": 0.5, "lz": 1.25, "nx": NX, "ny": NY, "nz": NZ},
        "flow": {"reynolds_bulk": 100.0, "initial": "laminar"},
        "plate": {"enabled": True, "height": 0.25, "markers": "coupler"},
        "coupling": {"enabled": True, "spinup_windows": 2},
    }
    return scene_from_dict(raw, check_files=False).values


def _lattice(spacing: float) -> tuple[np.ndarray, np.ndarray]:
    i, j, k = np.meshgrid(np.arange(NX), np.arange(NY), np.arange(LAYERS + ANCHORED),
                          indexing="ij")  # thickness fastest, as Body.box
    ref = np.column_stack([(i.ravel() + 0.5) * spacing, (j.ravel() + 0.5) * spacing,
                           (k.ravel() + 0.5 - ANCHORED) * spacing])
    return ref, k.ravel() < ANCHORED


def _write_labels(path: Path, labels: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    body = "\n".join(str(v) for v in labels)
    path.write_text("FoamFile\n{\n    format ascii;\n    class labelList;\n}\n\n"
                    f"{len(labels)}\n(\n{body}\n)\n")


def _write_vector(path: Path, values: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = "\n".join(f"({a!r} {b!r} {c!r})" for a, b, c in values.tolist())
    path.write_text("FoamFile\n{\n    format ascii;\n    class volVectorField;\n    object U;\n}"
                    f"\n\ninternalField nonuniform List<vector>\n{len(values)}\n(\n{rows}\n)\n;"
                    "\n")


def _write_scalar(path: Path, values: np.ndarray) -> None:
    rows = "\n".join(repr(v) for v in values.tolist())
    path.write_text("FoamFile\n{\n    format ascii;\n    class volScalarField;\n    object p;\n}"
                    f"\n\ninternalField nonuniform List<scalar>\n{len(values)}\n(\n{rows}\n)\n;"
                    "\n")


def make_run(case: Path, windows: int = 14) -> dict:
    """A coupled run folder: erosim_case.json, a laminar snapshot decomposed over two
    processors, and a history whose plate erodes a known pocket.

    Erosion: the top particle of every column with x < 0.5 L0 detaches at window 6, the one
    below it for x < 0.25 L0 at window 9. Loads: tau_x = 2 Pa + N(0, 0.1) on the top layer.
    """
    scene = _scene()
    dx, L0 = 0.125, scene["units"]["length"]
    spacing = dx * L0
    nu = 1.0 / scene["flow"]["reynolds_bulk"]
    info = {"scene": scene, "mesh": {"nx": NX, "ny": NY, "nz": NZ, "lx": 1.0, "ly": 0.5,
                                     "lz": 1.25, "dx": dx},
            "nu": nu, "reynolds_bulk": 100.0, "walls": {"bottom_z": 0.25, "top_z": 1.25}}
    (case / "erosim_case.json").write_text(json.dumps(info))
    # laminar parabola between the plate's top (0.25) and the top wall: u = 6 s (1 - s)
    z = (np.arange(NZ) + 0.5) * dx
    s = np.clip(z - 0.25, 0.0, None)
    u = np.repeat(6.0 * s * (1.0 - s), NX * NY)
    velocity = np.column_stack([u, np.zeros_like(u), np.zeros_like(u)])
    half = NX * NY * NZ // 2
    for rank, cells in enumerate((np.arange(half), np.arange(half, 2 * half))):
        proc = case / f"processor{rank}"
        _write_labels(proc / "constant" / "polyMesh" / "cellProcAddressing", cells)
        _write_vector(proc / "0.5" / "U", velocity[cells])
        _write_scalar(proc / "0.5" / "p", np.zeros(len(cells)))

    # the option's force record and the solver's log, one row a step: the plate carries
    # 0.9 of the top wall's laminar stress 6 nu (5 % noise on each), G h their sum
    steps = np.arange(1, 1501) * 1e-3
    noise = np.random.default_rng(11).normal(0.0, 0.05, (2, steps.size))
    tau_top, tau_plate = 6 * nu * (1 + noise[0]), 0.9 * 6 * nu * (1 + noise[1])
    (case / "postProcessing" / "ibm").mkdir(parents=True)
    np.savetxt(case / "postProcessing" / "ibm" / "forces.dat",
               np.column_stack([steps, tau_plate * 0.5, 0 * steps, 0 * steps, 1e-6 + 0 * steps,
                                100 + 0 * steps]), header="time Fx Fy Fz residual markers")
    (case / "log.pimpleFoam").write_text("".join(
        f"Time = {t:.6g}\n\nPressure gradient source: uncorrected Ubar = 1, pressure gradient "
        f"= {g:.10g}\n" for t, g in zip(steps, tau_top + tau_plate, strict=True)))
    ref, anchored = _lattice(spacing)
    n = len(ref)
    top_z = ref[:, 2].max()
    surface = np.flatnonzero(np.isclose(ref[:, 2], top_z))
    below = np.flatnonzero(np.isclose(ref[:, 2], top_z - spacing))
    static = {"arrays": {"reference_positions": (ref, "m", ""), "anchored": (anchored, "", ""),
                         "surface": (surface, "", "")},
              "attrs": {"scene": scene, "L0": L0, "U0": scene["units"]["velocity"],
                        "rho_f": 1000.0, "T0": L0 / scene["units"]["velocity"], "dx": dx},
              "n_surface": len(surface), "n_particles": n}
    history = History(case / "history.h5", static)
    rng = np.random.default_rng(11)
    detach_at = {int(p): 6 for p in surface if ref[p, 0] < 0.5 * L0}
    detach_at.update({int(p): 9 for p in below if ref[p, 0] < 0.25 * L0})
    eroded = np.zeros(n, bool)
    for w in range(windows):
        new = [p for p, at in detach_at.items() if at == w]
        eroded[new] = True
        damage = np.minimum(1.0, 0.05 * w * ~anchored)
        damage[eroded] = 1.0
        loads = np.zeros((len(surface), 3))
        loads[:, 0] = (2.0 + rng.normal(0.0, 0.1, len(surface))) / spacing
        broken = np.zeros((0, 6))
        if w == 3:  # two bonds at 45 deg in x-z, stretched 7 %
            i, j = surface[0], surface[0] - 1 + 4 * (LAYERS + ANCHORED)  # +x, -z neighbour
            xi = ref[j] - ref[i]
            broken = np.array([[w, i, j, *(1.07 * xi)], [w, i, j, *(1.07 * xi)]])
        det = np.array([[w, 0.01 * w, p, *ref[p], 1.0, 0.0, 0.0] for p in new]).reshape(-1, 9)
        history.append({"index": w, "time": 0.1 * (w + 1), "time_s": 0.02 * (w + 1),
                        "duration": 0.1, "steps": 10, "coupled": int(w >= 2),
                        "force": [0.004, 0.0, 0.0], "force_n": [0.01, 0.0, 0.0],
                        "solid_load_n": [0.01, 0.0, 0.0], "eroded": int(eroded.sum()),
                        "bonds_broken": 2 * int(w >= 3), "residual": 1e-4,
                        "timing": [1.0, 0.1, 0.01, 0.01]},
                       loads, np.zeros((len(surface), 3)), damage, broken, det)
    history.close()
    return {"spacing": spacing, "nu": nu, "plate": 0.25 * L0}


def test_sector_heights_of_a_known_eroded_pocket(tmp_path):
    geometry = make_run(tmp_path)
    spacing, plate = geometry["spacing"], geometry["plate"]
    run = open_run(tmp_path)
    try:
        last = int(run.window_index[-1])
        heights = run.column_heights(run.eroded_mask(last))
        expected = np.full((NX, NY), plate)
        expected[: NX // 2] = plate - spacing  # x < 0.5 L0: the top layer gone
        expected[: NX // 4] = plate - 2 * spacing  # x < 0.25 L0: down to the anchored layers
        np.testing.assert_allclose(heights, expected, rtol=ROUND_OFF)
        # sectors coarser than the lattice average the columns; finer ones are clamped
        assert sector_grid((NX, NY), (100, 30)) == (NX, NY)
        coarse = sector_heights(heights, (2, 1))
        np.testing.assert_allclose(coarse[:, 0], [plate - 1.5 * spacing, plate], rtol=ROUND_OFF)
        # before window 6 nothing has eroded
        np.testing.assert_allclose(run.column_heights(run.eroded_mask(5)), plate, rtol=ROUND_OFF)
    finally:
        run.close()


def test_report_of_a_synthetic_run_writes_every_output(tmp_path):
    case = tmp_path / "run"
    case.mkdir()
    geometry = make_run(case)
    out = tmp_path / "report"
    code = cli_main(["report", str(case), "-o", str(out), "--region", "0,0.5,0,0.5"])
    assert code == 0
    report = json.loads((out / JSON_NAME).read_text())
    for key in ("run", "flow", "loads", "damage", "erosion", "missing", "figures"):
        assert key in report
    for name in report["figures"].values():
        assert (out / name).stat().st_size > 5000, name
    assert len(report["figures"]) >= 12
    page = (out / MARKDOWN_NAME).read_text()
    for name in report["figures"].values():
        assert f"]({name})" in page

    flow = report["flow"]
    assert flow["n_snapshots"] == 1 and flow["snapshots_decomposed"]
    # laminar parabola from the plate's top: tau_mu = 6 nu at both walls, no Reynolds stress
    assert flow["tau_mu"]["elastic"] == pytest.approx(6 * geometry["nu"], rel=1e-9)
    assert flow["tau_mu"]["rigid"] == pytest.approx(6 * geometry["nu"], rel=1e-9)
    assert flow["tau_R"]["elastic"] == pytest.approx(0.0, abs=ROUND_OFF)
    assert flow["tau_w_ratio_elastic_rigid"] == pytest.approx(1.0, rel=1e-9)
    # the key numbers' elastic over rigid stress is one, the per-step momentum balance's, over
    # the coupled windows before the first detachment (fluid time 0.2-0.6: 400 steps), with
    # its standard error: 0.9 within three of them. The error is the larger of batch means'
    # and the ratio sampled every 0.05 T0 (8 samples of a ratio with 7 % noise a step: about
    # 0.9 x 0.07 / sqrt(8) = 0.022)
    walls = report["wall_stress_ratio"]
    assert walls["window_T0"] == pytest.approx([0.2, 0.6], abs=1e-9)
    assert walls["span"] == "the coupled windows before the first detachment"
    assert 0.01 < walls["standard_error"] < 0.05
    assert abs(walls["ratio"] - 0.9) < 3 * walls["standard_error"]
    assert page.count("tau_w,elastic / tau_w,rigid") == 1
    assert f"| {walls['ratio']:.3f} +- {walls['standard_error']:.3f} | 0.96 |" in page
    # the rigid wall's per-point shear is the same everywhere: 6 nu rho_f U0^2 [Pa]
    rigid = report["loads"]["rigid"]["tau_x"]
    assert rigid["std"] == pytest.approx(0.0, abs=1e-9)
    assert rigid["mean"] == pytest.approx(6 * geometry["nu"] * 1000 * 0.5**2, rel=1e-9)
    # elastic loads: 2 Pa + N(0, 0.1): mean within 5 standard errors of the sample
    elastic = report["loads"]["elastic"]["tau_x"]
    assert elastic["mean"] == pytest.approx(2.0, abs=5 * 0.1 / math.sqrt(elastic["n"]))

    run = report["run"]
    assert run["eroded_particles"] == NX // 2 * NY + NX // 4 * NY
    assert run["first_detachment_t_solid_s"] == pytest.approx(0.02 * 5, rel=1e-9)
    damage = report["damage"]
    # one clock: the first detachment's time is its window's time since the solid started
    # (the history's detachment rows carry another, the solid's, which the report ignores)
    assert damage["first_detachment"]["t_solid_s"] == run["first_detachment_t_solid_s"]
    assert damage["early_bonds"]["median_stretch"] == pytest.approx(0.07, rel=1e-9)
    assert damage["early_bonds"]["most_broken_xz_angle_deg"] == pytest.approx(135.0)
    erosion = report["erosion"]
    assert erosion["sectors"] == [NX, NY]
    assert erosion["max_depth_m"] == pytest.approx(2 * geometry["spacing"], rel=1e-9)
    assert erosion["regions"][0]["source"] == "user"
    assert any("100 x 30 sectors asked for" in note for note in report["missing"])


def test_report_of_a_run_without_detachments_says_what_is_missing(tmp_path):
    make_run(tmp_path, windows=5)  # detachments start at window 6
    report = make_report(tmp_path, tmp_path / "out", quiet=True)
    notes = " ".join(report["missing"])
    assert "no detachments yet: first-particle history skipped" in notes
    assert "nothing has eroded" in notes
    assert report["run"]["eroded_particles"] == 0


def test_the_found_region_is_an_eroded_one_not_one_that_barely_eroded():
    # 40 x 20 sectors of a plate 10 mm thick: a patch eroded 1-4 mm deep (unevenly, as a
    # surface tears) at x sectors 24-33, y 4-15, and one sector elsewhere eroded 0.01 mm
    plate = 10e-3
    heights = np.full((40, 20), plate)
    rng = np.random.default_rng(5)
    heights[24:34, 4:16] -= rng.uniform(1e-3, 4e-3, size=(10, 12))
    heights[5, 17] -= 1e-5
    region, _ = find_even_region(heights, plate, (1.0, 0.5), (8, 8))
    assert 24 / 40 <= region.x0 and region.x1 <= 34 / 40  # inside the patch
    assert 4 / 40 <= region.y0 and region.y1 <= 16 / 40
    # a patch smaller than a block: the block with the most eroded in it
    heights = np.full((40, 20), plate)
    heights[30:33, 10:13] -= 2e-3
    heights[5, 17] -= 1e-5
    region, _ = find_even_region(heights, plate, (1.0, 0.5), (8, 8))
    assert region.x0 <= 30 / 40 and 33 / 40 <= region.x1
    assert find_even_region(np.full((40, 20), plate), plate, (1.0, 0.5), (8, 8)) is None


def test_region_argument_is_checked():
    region = parse_region("1.9,2.6,1.2,1.5")
    assert (region.x0, region.x1, region.y0, region.y1) == (1.9, 2.6, 1.2, 1.5)
    with pytest.raises(ValueError, match="x0 < x1"):
        parse_region("2.6,1.9,1.2,1.5")
    with pytest.raises(ValueError, match="x0,x1,y0,y1"):
        parse_region("1,2,3")


def eroded_stress_time(t: float, tau0: float, slope: float, tau_c: float) -> float:
    """int_0^t max(tau0 + slope s - tau_c, 0) ds [Pa s]."""
    if slope == 0.0:
        return max(tau0 - tau_c, 0.0) * t
    t_on = max((tau_c - tau0) / slope, 0.0)
    if t <= t_on:
        return 0.0
    return (tau0 - tau_c) * (t - t_on) + 0.5 * slope * (t**2 - t_on**2)


def make_eroding_run(case: Path, tau_c: float, k_d: float, seed: int = 5, tau0: float = 1.0,
                     slope: float = 0.02, solid: dict | None = None) -> dict:
    """A coupled history whose plate erodes by v = k_d (tau - tau_c), with the exposed
    surface's loads recorded: tau(t) = tau0 + slope t Pa on every column (noise 0.05 Pa), the
    force on the plate their mean times its area; column c sheds its top particle whenever its
    depth d(t) + phi_c passes a layer (phi_c uniform in one spacing, so the mean height over
    the columns is h_p - d(t)). ``solid``: scene [solid] keys."""
    nx, ny, layers, anchored = 16, 8, 8, 2
    raw = {"scene": {"name": "eroding"},
           "domain": {"lx": 1.0, "ly": 0.5, "lz": 1.5, "nx": nx, "ny": ny, "nz": 24},
           "flow": {"reynolds_bulk": 100.0, "initial": "laminar"},
           "plate": {"enabled": True, "height": 0.5, "markers": "coupler"},
           "coupling": {"enabled": True, "spinup_windows": 1}, "solid": solid or {}}
    scene = scene_from_dict(raw, check_files=False).values
    L0 = scene["units"]["length"]
    spacing = L0 / 16
    (case / "erosim_case.json").write_text(json.dumps({"scene": scene, "mesh": {
        "nx": nx, "ny": ny, "nz": 24, "lx": 1.0, "ly": 0.5, "lz": 1.5, "dx": 1 / 16},
        "nu": 0.01, "reynolds_bulk": 100.0, "walls": {"bottom_z": 0.5, "top_z": 1.5}}))
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(layers + anchored),
                          indexing="ij")
    ref = np.column_stack([(i.ravel() + 0.5) * spacing, (j.ravel() + 0.5) * spacing,
                           (k.ravel() + 0.5 - anchored) * spacing])
    fixed = k.ravel() < anchored
    surface = np.flatnonzero(k.ravel() == layers + anchored - 1)
    static = {"arrays": {"reference_positions": (ref, "m", ""), "anchored": (fixed, "", ""),
                         "surface": (surface, "", "")},
              "attrs": {"scene": scene, "L0": L0, "U0": scene["units"]["velocity"],
                        "rho_f": 1000.0, "T0": L0 / scene["units"]["velocity"],
                        "dx": 1 / 16},
              "n_surface": len(surface), "n_particles": len(ref)}
    history = History(case / "history.h5", static)
    area = 1.0 * 0.5 * L0**2
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, spacing, len(surface))
    t_end, windows = 150.0, 151
    eroded = np.zeros(len(ref), bool)
    before = eroded.copy()
    for w in range(windows):
        t = t_end * (w - 1) / (windows - 2) if w else 0.0  # window 0: spin-up
        depth = k_d * eroded_stress_time(t, tau0, slope, tau_c)  # int v dt
        shed = np.floor((depth + phase) / spacing).astype(int)  # layers gone per column
        for c, top in enumerate(surface):
            eroded[top - min(shed[c], layers) + 1:top + 1] = True
        new = np.flatnonzero(eroded & ~before)
        before = eroded.copy()
        exposed_index = surface - np.minimum(shed, layers)
        exposed_index = np.where(shed < layers, exposed_index, -1)
        tau = tau0 + slope * t + rng.normal(0.0, 0.05, len(surface))
        exposed_loads = np.zeros((len(surface), 3))
        exposed_loads[:, 0] = np.where(exposed_index >= 0, tau / spacing, 0.0)
        damage = eroded.astype(float)
        det = np.array([[w, t, p, *ref[p], tau[0] / spacing, 0.0, 0.0] for p in new])
        history.append({"index": w, "time": 0.1 * (w + 1), "time_s": t,
                        "duration": 0.1, "steps": 10, "coupled": int(w >= 1),
                        "force": [0.004, 0.0, 0.0], "force_n": [tau.mean() * area, 0.0, 0.0],
                        "solid_load_n": [0.01, 0.0, 0.0], "eroded": int(eroded.sum()),
                        "bonds_broken": 0, "residual": 1e-4, "timing": [1.0, 0.1, 0.01, 0.01]},
                       np.where((exposed_index == surface)[:, None], exposed_loads, 0.0),
                       np.zeros((len(surface), 3)), damage, np.zeros((0, 6)),
                       det.reshape(-1, 9), exposed=(exposed_index, exposed_loads))
    history.close()
    return {"spacing": spacing}


def test_erosion_law_of_a_plate_eroding_by_a_known_law_is_recovered(tmp_path):
    # The whole pipeline: sector heights from the detachments, the stress of the exposed
    # surface as it erodes (history exposed_loads), time bins, the regression.
    tau_c, k_d = 1.5, 2.0e-4
    make_eroding_run(tmp_path, tau_c, k_d)
    report = make_report(tmp_path, tmp_path / "out", regions=[parse_region("0,1,0,0.5")],
                         quiet=True)
    fit = report["erosion"]["regions"][0]["fit"]
    assert fit["determined"]
    # every time bin has the stress of the surface that erodes (the original top layer's loads
    # alone would leave 3 of the 8 bins)
    assert fit["n"] == 8
    # within three standard errors and within 10 %: the mean of 128 staggered columns follows
    # h_p - d(t) to about 0.03 spacing, the stress noise averages out over a bin
    assert abs(fit["tau_c"] - tau_c) < 3 * fit["tau_c_se"] + 1e-3
    assert abs(fit["k_d"] - k_d) < 3 * fit["k_d_se"] + 1e-9
    assert fit["tau_c"] == pytest.approx(tau_c, rel=0.1)
    assert fit["k_d"] == pytest.approx(k_d, rel=0.1)


def test_erosim_law_prints_the_known_law_in_one_line_with_its_figure(tmp_path, capsys):
    # the run eroding by v = k_d (tau - tau_c) of the test above: `erosim law` gives tau_c and
    # k_d within three standard errors, says the law is determined, sets them beside the
    # thesis's with the ratios, and writes law.json and law.png
    make_eroding_run(tmp_path, 1.5, 2.0e-4)
    assert cli_main(["law", str(tmp_path), "--region", "0,1,0,0.5"]) == 0
    out = capsys.readouterr().out
    record = json.loads((tmp_path / "law" / "law.json").read_text())
    assert (tmp_path / "law" / "law.png").stat().st_size > 0
    fit = record["regions"][0]["fit"]
    assert record["regions"][0]["determined"]
    assert abs(fit["tau_c"] - 1.5) < 3 * fit["tau_c_se"] + 1e-3
    assert abs(fit["k_d"] - 2.0e-4) < 3 * fit["k_d_se"] + 1e-9
    line = record["lines"][0]
    assert line in out and f"determined (thesis: tau_c = {THESIS_TAU_C:g}" in line
    assert f"tau_c = {fit['tau_c']:.3g} +- {fit['tau_c_se']:.2g} Pa" in line
    # the ratio to the thesis's k_d, 2e-4 / 7.59e-5 = 2.6
    assert f"{fit['k_d'] / THESIS_K_D:.3g} +-" in line


def test_erosim_law_says_why_a_law_is_not_determined(tmp_path, capsys):
    from coupler.report.erosion import determination

    # no erosion at all: no region, and the line says so
    make_eroding_run(tmp_path, 50.0, 2.0e-4)  # tau never reaches tau_c
    assert cli_main(["law", str(tmp_path)]) == 0
    assert "no region: nothing has eroded" in capsys.readouterr().out
    # the three criteria, each with its reason
    assert "not above zero by two standard errors" in determination(
        {"k_d": 1e-5, "k_d_se": 1e-5, "tau_c": 1.0, "tau_c_se": 0.1})
    assert "not under half of tau_c" in determination(
        {"k_d": 1e-4, "k_d_se": 1e-5, "tau_c": 1.0, "tau_c_se": 0.6})
    # a threshold below zero is an extrapolation: the region eroded at every stress reached
    assert "not above zero: the region erodes at every stress" in determination(
        {"k_d": 1e-4, "k_d_se": 1e-5, "tau_c": -2.0, "tau_c_se": 0.5})
    assert determination({"k_d": 1e-4, "k_d_se": 1e-5, "tau_c": 1.0, "tau_c_se": 0.4}) is None


def test_a_flow_speed_ladder_recovers_the_law_and_a_run_below_tau_c_bounds_it(tmp_path, capsys):
    # four runs of one material under constant stresses 1.0, 1.5, 2.0, 2.5 Pa, eroding by
    # v = k_d (tau - tau_c) with tau_c = 1.2 Pa: the first does not erode (it bounds tau_c from
    # below), the other three give the line. The mean of 128 staggered columns follows
    # h_p - v t to about 0.03 spacing (the slope to well under 1 %), the force's stress noise
    # (0.05 Pa a column) averages to under 0.01 Pa over a window.
    from coupler.report.ladder import ladder_law

    tau_c, k_d = 1.2, 2.0e-4
    runs = []
    for k, tau in enumerate((1.0, 1.5, 2.0, 2.5)):
        case = tmp_path / f"run{k}"
        case.mkdir()
        make_eroding_run(case, tau_c, k_d, seed=k, tau0=tau, slope=0.0)
        runs.append(case)
    record = ladder_law(runs, tmp_path / "ladder")
    points, fit = record["points"], record["fit"]
    assert [p["eroding"] for p in points] == [False, True, True, True]
    # a run's onset: nothing detaches from the run that holds; the others lose particles
    # before their mean depth passes the span's start
    assert points[0]["first_detachment_s"] is None
    assert all(p["first_detachment_s"] < p["span_s"][0] for p in points[1:])
    for p, tau in zip(points[1:], (1.5, 2.0, 2.5), strict=True):
        assert p["tau"] == pytest.approx(tau, abs=0.01)
        assert p["v"] == pytest.approx(k_d * (tau - tau_c), rel=0.02)
    assert record["determined"] and fit["bounded_by"] == [str(runs[0])]
    assert fit["tau_c"] == pytest.approx(tau_c, rel=0.03)
    assert fit["k_d"] == pytest.approx(k_d, rel=0.03)
    assert abs(fit["tau_c"] - tau_c) < 3 * fit["tau_c_se"] + 1e-3
    assert (tmp_path / "ladder" / "ladder.png").stat().st_size > 0
    # the command: the runs' lines and the ladder's, into their common folder's law_ladder/
    assert cli_main(["law", *map(str, runs)]) == 0
    out = capsys.readouterr().out
    assert "does not erode" in out and "ladder of 4 runs: tau_c = " in out
    assert "; determined (thesis" in out
    assert (tmp_path / "law_ladder" / "ladder.json").exists()
    # the threshold lies between the stress of the run that holds and that of the lowest that
    # erodes; a run that holds above the line's tau_c says the line does not reach down to it
    assert fit["threshold_between_Pa"] == pytest.approx([1.0, 1.5], abs=0.01)
    held = tmp_path / "held"
    held.mkdir()
    make_eroding_run(held, 1.6, k_d, seed=7, tau0=1.4, slope=0.0)  # holds at 1.4 Pa
    record = ladder_law([held, *runs[1:]], tmp_path / "ladder_held")
    assert not record["determined"]
    assert "does not erode at tau = 1.4 Pa" in record["why_not"]
    assert "not a line down to the threshold, which lies between 1.4 and 1.5 Pa" in (
        record["why_not"])


def test_a_ladder_refuses_runs_of_two_materials(tmp_path):
    from coupler.report.ladder import ladder_law

    for k, energy in enumerate((1.0e-3, 2.0e-3)):
        (tmp_path / f"run{k}").mkdir()
        make_eroding_run(tmp_path / f"run{k}", 1.2, 2e-4, tau0=2.0, slope=0.0,
                         solid={"fracture_energy": energy})
    with pytest.raises(ValueError, match=r"\[solid\] fracture_energy is 0.001 in .* and 0.002"):
        ladder_law([tmp_path / "run0", tmp_path / "run1"], tmp_path / "ladder")


def test_the_law_without_a_threshold_is_the_weighted_line_through_the_origin():
    # v = k tau through points with errors in v alone: the weighted least squares k =
    # sum(w tau v) / sum(w tau^2), w = 1 / v_se^2, its variance 1 / sum(w tau^2); points on the
    # line give chi^2 = 0, and scatter beyond the errors scales the error up by sqrt(chi^2/dof)
    from coupler.report.ladder import fit_proportional

    tau = np.array([1.0, 1.5, 2.0, 3.0])
    v_se = np.array([1e-5, 2e-5, 1e-5, 4e-5])
    fit = fit_proportional(tau, np.zeros(4), 2.5e-4 * tau, v_se)
    assert fit["k"] == pytest.approx(2.5e-4, rel=1e-12) and fit["chi2_dof"] == pytest.approx(0)
    w = 1.0 / v_se**2
    assert fit["k_se"] == pytest.approx(1.0 / np.sqrt(np.sum(w * tau**2)), rel=1e-12)
    v = 2.5e-4 * tau + np.array([3e-5, -3e-5, 3e-5, -3e-5])  # 3 se off at the first point
    fit = fit_proportional(tau, np.zeros(4), v, v_se)
    k = np.sum(w * tau * v) / np.sum(w * tau**2)
    chi2 = np.sum(w * (v - k * tau) ** 2)
    assert fit["k"] == pytest.approx(k, rel=1e-12)
    assert fit["chi2_dof"] == pytest.approx(chi2 / 3, rel=1e-12) and chi2 / 3 > 1
    assert fit["k_se"] == pytest.approx(np.sqrt(chi2 / 3 / np.sum(w * tau**2)), rel=1e-12)
    # a stress error counts through the slope (effective variance): the error grows
    wide = fit_proportional(tau, np.full(4, 0.2), 2.5e-4 * tau, v_se)
    assert wide["k"] == pytest.approx(2.5e-4, rel=1e-12)
    assert wide["k_se"] > 1.0 / np.sqrt(np.sum(w * tau**2))
    assert fit_proportional(np.zeros(2), np.zeros(2), np.ones(2), np.ones(2)) is None


def test_a_ladder_point_carries_its_rate_per_stress(tmp_path):
    # the eroding point's v / tau, its error from v's and tau's (independent), and the ladder's
    # law without a threshold through its points
    from coupler.report.data import open_run
    from coupler.report.ladder import erosion_point, ladder_law

    make_eroding_run(tmp_path, 1.2, 2e-4, tau0=2.0, slope=0.0)
    run = open_run(tmp_path)
    try:
        p = erosion_point(run)
    finally:
        run.close()
    assert p["v"] == pytest.approx(2e-4 * (2.0 - 1.2), rel=0.02)
    assert p["rate_per_stress"] == pytest.approx(p["v"] / p["tau"], rel=1e-12)
    assert p["rate_per_stress_se"] == pytest.approx(p["rate_per_stress"] * np.hypot(
        p["v_se"] / p["v"], p["tau_se"] / p["tau"]), rel=1e-12)
    record = ladder_law([tmp_path], tmp_path / "ladder")
    assert record["proportional"]["k"] == pytest.approx(p["rate_per_stress"], rel=1e-6)
    assert record["lines"][-1].startswith("without a threshold, v_er = k tau: k = ")
