"""Means of sampled time series with their statistical error.

A time-mean from a finite record of a turbulent signal is uncertain by an amount set by how long
the signal stays correlated, not by the number of samples. :func:`mean_with_error` estimates
that correlation time from the record's own autocorrelation.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mean_with_error"]


def mean_with_error(series: np.ndarray, dt: float) -> dict[str, float]:
    """Mean of an evenly sampled, correlated series with its standard error.

    The integral time ``T_i = dt (1/2 + sum_{k>=1} rho_k)``, the autocorrelation ``rho``
    summed up to its first zero (at most half the record); the standard error
    ``sd sqrt(2 T_i / T)`` for a span ``T = N dt`` (exact for a first-order autoregressive
    series, whose ``T_i = dt (1 + phi) / (2 (1 - phi))``).

    Parameters
    ----------
    series : numpy.ndarray
        The samples, evenly spaced in time.
    dt : float
        The sampling interval.

    Returns
    -------
    dict
        ``mean``, ``sd`` (the population standard deviation), ``integral_time`` (at least
        ``dt/2``) and ``standard_error`` of the mean; all zero but the mean for a constant
        series.

    Raises
    ------
    ValueError
        With fewer than 4 samples.
    """
    x = np.asarray(series, dtype=float)
    n = x.size
    if n < 4:
        raise ValueError(f"mean_with_error: {n} samples are too few for an error estimate")
    d = x - x.mean()
    var = float(d @ d) / n
    if var == 0.0:
        return {"mean": float(x.mean()), "sd": 0.0, "integral_time": 0.0,
                "standard_error": 0.0}
    spectrum = np.fft.rfft(d, 2 * n)  # autocovariance by FFT, zero-padded (no wrap-around)
    acov = np.fft.irfft(spectrum * np.conj(spectrum))[:n] / np.arange(n, 0, -1)
    rho = acov / acov[0]
    half = rho[: max(2, n // 2)]
    first_zero = int(np.argmax(half <= 0)) or half.size
    integral = dt * (float(np.sum(rho[:first_zero])) - 0.5)
    integral = max(integral, 0.5 * dt)
    return {"mean": float(x.mean()), "sd": math.sqrt(var), "integral_time": integral,
            "standard_error": math.sqrt(var * 2 * integral / (n * dt))}
