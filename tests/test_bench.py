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
