"""The analysis behind ``erosim bench``: Pareto fronts, power-law fits, the cheapest setting for
an accuracy, outcome classes (a deliberately unstable solid step is a detected failure), the
window comparison, and the charts. No OpenFOAM: fast."""

from __future__ import annotations

import numpy as np
import pytest

from coupler.bench.analysis import (
    DETECTED,
    STABLE,
    UNDETECTED,
    fit_power_law,
    growth_over_run,
    pareto_front,
    recommend,
    run_outcome,
)
from peridynamics.solid import InstabilityError


def test_pareto_front_of_a_known_point_set():
    cost = [1.0, 2.0, 3.0, 4.0, 5.0, 0.5, np.nan]
    error = [5.0, 3.0, 4.0, 1.0, 1.0, 9.0, 0.0]
    # (3, 4) is dominated by (2, 3); (5, 1) by (4, 1) (same error, cheaper); the NaN point
    # never counts; (0.5, 9) is the cheapest, so it is on the front.
    assert pareto_front(cost, error).tolist() == [5, 0, 1, 3]


def test_pareto_front_keeps_equal_points_and_drops_dominated_ones():
    # Two identical points dominate each other in neither coordinate strictly: both stay.
    assert pareto_front([1, 1, 2], [1, 1, 2]).tolist() == [0, 1]


def test_power_law_fit_recovers_the_exponent():
    x = np.geomspace(1e2, 1e6, 7)
    p, a = fit_power_law(x, 3.0 * x**1.5)
    assert p == pytest.approx(1.5, abs=1e-12) and a == pytest.approx(3.0, rel=1e-10)
    rng = np.random.default_rng(1)  # 2 % multiplicative noise over four decades
    p, _ = fit_power_law(x, 2e-6 * x * np.exp(0.02 * rng.standard_normal(len(x))))
    assert p == pytest.approx(1.0, abs=0.02)
    with pytest.raises(ValueError):
        fit_power_law([1.0], [1.0])


def test_recommend_picks_the_cheapest_setting_that_reaches_the_target():
    pts = [{"n": 16, "cost": 1.0, "error": 4e-3}, {"n": 32, "cost": 3.0, "error": 9e-4},
           {"n": 64, "cost": 9.0, "error": 2e-4}, {"n": 8, "cost": 0.2, "error": np.nan}]
    assert recommend(pts, 5e-3)["n"] == 16
    assert recommend(pts, 1e-3)["n"] == 32
    assert recommend(pts, 1e-5) is None


def test_an_unstable_solid_step_is_a_detected_failure_and_a_stable_one_is_stable():
    from coupler.bench.solid import _energy_bounded, _unstable_block

    unstable = run_outcome(_unstable_block("verlet", 1.5, steps=300), (InstabilityError,),
                           _energy_bounded)
    assert unstable.status == DETECTED
    assert "InstabilityError" in unstable.error
    stable = run_outcome(_unstable_block("verlet", 0.5, steps=300), (InstabilityError,),
                         _energy_bounded)
    assert stable.status == STABLE
    assert stable.metrics["energy_growth"] < 2.0  # Verlet below its bound conserves energy


def test_a_blown_up_body_that_lost_all_its_energy_is_not_stable():
    # the damping map's c = 3e6 at 0.5 x the undamped bound read "stable" before: the energy
    # grew 5e18x, every bond broke, and the detached body ended with no energy at all
    from coupler.bench.solid import _energy_bounded

    blown = {"energy_growth": 0.0, "peak_energy_growth": 5e18, "late_over_early": 0.0,
             "bonds_broken": 1440}
    assert "peak over the run" in _energy_bounded(blown)
    torn = dict(blown, peak_energy_growth=3.0)
    assert "bonds broke" in _energy_bounded(torn)
    growing = dict(torn, bonds_broken=0, late_over_early=30.0)
    assert "last quarter" in _energy_bounded(growing)
    assert _energy_bounded(dict(growing, late_over_early=0.9)) is None


def test_growth_over_a_run_compares_its_last_quarter_with_its_first():
    t = np.arange(100)
    assert growth_over_run(np.sin(t)) == pytest.approx(1.0, abs=0.01)  # bounded
    assert growth_over_run(np.exp(-t / 10.0)) < 1e-2  # damped
    assert growth_over_run(1.05**t * np.sin(t)) > 10.0  # growing 5 % per sample
    assert growth_over_run([1.0, np.nan, 2.0]) == np.inf


def test_a_coupled_run_whose_plate_motion_grows_is_not_stable():
    from coupler.bench.coupling import _bounded, soft_plate, static_displacement, surface_motion

    raw = soft_plate(20.0)
    u_static = static_displacement(raw)
    # top-layer displacements (window, particle, 3): an oscillation about the static state
    t = np.arange(80)[:, None, None]
    steady = u_static * (1 - np.cos(2 * np.pi * t / 17)) * np.ones((1, 4, 3))
    motion = surface_motion(steady)  # from the first window the plate moved (t = 1)
    assert motion.shape == (79,) and motion[0] == pytest.approx(np.abs(steady[1]).max())
    check = _bounded(raw)
    metrics = {"max_abs_displacement": 2 * u_static,
               "oscillation_growth": growth_over_run(motion)}
    assert check(metrics) is None
    t = t[:40]  # an oscillation about the static state growing 5 % per window: 7.7x static
    growing = u_static * (1 - np.cos(2 * np.pi * t / 17) * 1.05**t) * np.ones((1, 4, 3))
    metrics = {"max_abs_displacement": float(np.abs(growing).max()),
               "oscillation_growth": growth_over_run(surface_motion(growing))}
    assert metrics["max_abs_displacement"] < 10 * u_static
    assert "grew" in check(metrics)


def test_unbounded_results_and_crashes_are_undetected_failures():
    out = run_outcome(lambda: {"u": np.inf}, (InstabilityError,),
                      lambda m: None if np.isfinite(m["u"]) else "u is not finite")
    assert out.status == UNDETECTED and out.reason == "u is not finite"
    crash = run_outcome(lambda: 1 / 0, (InstabilityError,), lambda m: None)
    assert crash.status == UNDETECTED and "ZeroDivisionError" in crash.reason


def test_window_comparison_averages_the_reference_over_each_window():
    from coupler.bench.coupling import _compare

    t_ref = np.arange(1, 101) * 0.01  # window of one step, dt = 0.01
    ref = {"time": t_ref, "duration": np.full(100, 0.01), "force_x": np.sin(t_ref),
           "top_x": t_ref.copy()}
    # a run with windows of 10 steps whose window-mean force is the exact window mean of the
    # reference and whose displacement matches at its window ends: no error
    t = t_ref[9::10]
    mean_force = np.sin(t_ref).reshape(10, 10).mean(axis=1)
    run = {"time": t, "duration": np.full(10, 0.1), "force_x": mean_force, "top_x": t.copy()}
    err = _compare(run, ref)
    assert err["error_load"] < 1e-12 and err["error_displacement"] < 1e-12
    run["top_x"] = t - 0.05  # lags by 0.05 of a reference whose largest value is 1
    assert _compare(run, ref)["error_displacement"] == pytest.approx(0.05, rel=1e-9)


def test_charts_are_written_with_the_front_marked(tmp_path):
    from coupler.bench import charts

    pts = [{"s": "a", "l": str(i), "cost": c, "error": e}
           for i, (c, e) in enumerate([(1, 1e-1), (2, 1e-2), (4, 2e-2), (8, 1e-3)])]
    fig, (ax,) = charts.figure()
    front = charts.pareto_chart(ax, pts, "s", "l", "cost [core-s]", "error", "t")
    assert front.tolist() == [0, 1, 3]
    assert "Pareto front" in [t.get_text() for t in ax.get_legend().get_texts()]
    path = charts.save(fig, tmp_path / "p.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_subcommand_is_registered():
    from coupler.cli import build_parser

    args = build_parser().parse_args(["bench", "--quick", "-o", "x"])
    assert args.quick and args.output == "x"


def test_cost_split_reads_the_option_timing_columns_of_a_known_record():
    # A record of 2-step windows, 0.1 s per step: each part a different known time, the
    # exchange (30 ms, 25 of them waiting) and the scatter (1 ms) at each window's first step.
    from coupler.bench.cost import _option_split
    from coupler.foam.records import IBM_TIMING_COLUMNS

    n = 9
    parts = {"predictor_s": 0.02, "stencil_s": 0.001, "iterations_s": 0.004, "source_s": 0.005}
    rows = np.zeros((n, 1 + len(IBM_TIMING_COLUMNS)))
    col = {name: k + 1 for k, name in enumerate(IBM_TIMING_COLUMNS)}
    rows[:, 0] = 0.01 * np.arange(1, n + 1)
    rows[:, col["clock_s"]] = 5.0 + 0.1 * np.arange(n)
    for name, seconds in parts.items():
        rows[:, col[name]] = seconds
    starts = np.arange(n) % 2 == 0
    rows[starts, col["exchange_s"]] = 0.03
    rows[starts, col["wait_s"]] = 0.025
    rows[starts, col["scatter_s"]] = 0.001
    split = _option_split(rows, 2, 6)
    assert split["step"] == pytest.approx(0.1)
    assert split["predictor"] == pytest.approx(0.02)
    assert split["forcing"] == pytest.approx(0.01)
    assert split["iterations"] == pytest.approx(0.004)
    assert split["waiting"] == pytest.approx(0.0125)
    assert split["exchange"] == pytest.approx(0.0025)
    assert split["scatter"] == pytest.approx(0.0005)
    assert split["solver"] == pytest.approx(0.1 - 0.02 - 0.01 - 0.015 - 0.0005)
