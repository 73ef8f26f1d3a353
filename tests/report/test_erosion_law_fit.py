"""The erosion law's fit (coupler.report.erosion.fit_erosion_law): v_er = k_d (tau - tau_c)
by least squares, with its standard errors, on laws with a known answer."""

from __future__ import annotations

import numpy as np
import pytest

from coupler import thesis
from coupler.report.erosion import fit_erosion_law

# the thesis's law (5.11) as the law to recover
THESIS_TAU_C, THESIS_K_D = thesis.TAU_C[0], thesis.K_D[0]
# Round-off: the synthetic answers are exact in real arithmetic
ROUND_OFF = 1e-12


def _noisy_law(rng: np.random.Generator, n: int = 12, tau_c: float = THESIS_TAU_C,
               k_d: float = THESIS_K_D, noise: float = 2e-5) -> tuple[np.ndarray, np.ndarray]:
    tau = rng.uniform(2.5, 6.0, n)
    return tau, k_d * (tau - tau_c) + rng.normal(0.0, noise, n)


def test_erosion_law_fit_recovers_tau_c_and_k_d_within_its_errors():
    rng = np.random.default_rng(20200101)
    tau, v = _noisy_law(rng)
    fit = fit_erosion_law(tau, v)
    assert fit is not None and fit["n"] == 12
    # 3 standard errors: a 0.3 % chance of a false failure for a correct fit
    assert abs(fit["tau_c"] - THESIS_TAU_C) < 3 * fit["tau_c_se"]
    assert abs(fit["k_d"] - THESIS_K_D) < 3 * fit["k_d_se"]
    # and the errors are informative, not huge: the noise is 2e-5 on a range of 2.7e-4
    assert fit["k_d_se"] < 0.2 * THESIS_K_D


def test_erosion_law_fit_is_exact_without_noise():
    tau = np.array([2.0, 3.0, 4.5, 6.0])
    fit = fit_erosion_law(tau, 5e-5 * (tau - 1.5))
    assert fit["tau_c"] == pytest.approx(1.5, rel=ROUND_OFF * 1e3)
    assert fit["k_d"] == pytest.approx(5e-5, rel=ROUND_OFF * 1e3)
    assert fit["r2"] == pytest.approx(1.0, abs=1e-9)


def test_erosion_law_standard_errors_cover_the_truth_at_the_nominal_rate():
    rng = np.random.default_rng(7)
    inside_k, inside_c, trials = 0, 0, 400
    for _ in range(trials):
        tau, v = _noisy_law(rng, n=20)
        fit = fit_erosion_law(tau, v)
        inside_k += abs(fit["k_d"] - THESIS_K_D) < fit["k_d_se"]
        inside_c += abs(fit["tau_c"] - THESIS_TAU_C) < fit["tau_c_se"]
    # one standard error covers 68 % (t with 18 dof: 67 %); 400 trials: binomial sd 2.4 %,
    # so 0.58-0.78 is a 4-sigma band. The delta-method tau_c error is approximate: same band.
    assert 0.58 < inside_k / trials < 0.78
    assert 0.58 < inside_c / trials < 0.78


def test_erosion_law_fit_needs_three_points():
    assert fit_erosion_law(np.array([1.0, 2.0]), np.array([0.0, 1.0])) is None
