"""Statistics of correlated time series (coupler.timeseries)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coupler.timeseries import mean_with_error


def test_mean_with_error_of_an_autoregressive_series():
    # AR(1), x_k = phi x_k-1 + e_k: integral time dt (1 + phi) / (2 (1 - phi)) and the standard
    # error of the mean sd sqrt((1 + phi) / (1 - phi) / N). Over 200 independent series the
    # estimated error must match the scatter of the means (within the 10 % that 200 samples
    # and the truncated autocorrelation allow) and cover the true mean 0 at the normal rate.
    rng = np.random.default_rng(7)
    phi, n, dt = 0.9, 4000, 0.05
    means, errors, times = [], [], []
    for _ in range(200):
        e = rng.standard_normal(n)
        x = np.empty(n)
        x[0] = e[0] / math.sqrt(1 - phi**2)
        for k in range(1, n):
            x[k] = phi * x[k - 1] + e[k]
        result = mean_with_error(x, dt)
        means.append(result["mean"])
        errors.append(result["standard_error"])
        times.append(result["integral_time"])
    exact_error = math.sqrt((1 + phi) / (1 - phi) / n) / math.sqrt(1 - phi**2)
    assert np.std(means) == pytest.approx(exact_error, rel=0.12)
    assert np.mean(errors) == pytest.approx(exact_error, rel=0.10)
    assert np.mean(times) == pytest.approx(dt * (1 + phi) / (2 * (1 - phi)), rel=0.10)
    inside = np.mean(np.abs(means) < 1.96 * np.asarray(errors))
    assert 0.89 <= inside <= 0.99
    with pytest.raises(ValueError, match="too few"):
        mean_with_error(np.ones(3), dt)
