"""The analysis behind the benchmark charts: Pareto fronts, power-law fits, outcome classes.

Pure numpy, no solver: these are the parts ``tests/bench/test_bench.py`` checks on known data.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "DETECTED",
    "STABLE",
    "UNDETECTED",
    "Outcome",
    "fit_power_law",
    "growth_over_run",
    "pareto_front",
    "recommend",
    "run_outcome",
]

#: the three points of a stability map
STABLE = "stable"
DETECTED = "detected failure"
UNDETECTED = "failure the checks missed"


@dataclass
class Outcome:
    """How one run of a stability map ended.

    ``status`` is one of STABLE, DETECTED (the code raised its own instability error, named in
    ``error``) or UNDETECTED (the run ended normally but its result is non-finite or unbounded:
    ``reason`` says why).
    """

    status: str
    error: str = ""
    reason: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def run_outcome(
    run: Callable[[], dict[str, Any]],
    detected: tuple[type[BaseException], ...],
    bounded: Callable[[dict[str, Any]], str | None],
) -> Outcome:
    """Run ``run()`` and classify it.

    An exception of a ``detected`` type is a detected failure; any other exception (a crash,
    not a message of the code's own checks) is an failure the checks missed. A normal return is then
    checked by ``bounded(metrics)``, which returns a reason when the result is non-finite or
    unbounded (an failure the checks missed), else None (stable).
    """
    try:
        metrics = run()
    except detected as exc:
        return Outcome(DETECTED, error=_first_line(exc))
    except Exception as exc:  # noqa: BLE001 - a crash is a point of the map, not the end
        return Outcome(UNDETECTED, reason=f"crashed: {_first_line(exc)}")
    reason = bounded(metrics)
    if reason:
        return Outcome(UNDETECTED, reason=reason, metrics=metrics)
    return Outcome(STABLE, metrics=metrics)


def growth_over_run(series: Sequence[float], part: float = 0.25) -> float:
    """Largest |x| over the last ``part`` of a run over the largest |x| over its first ``part``.

    The independent measure of a stability map: an oscillation that stays bounded gives about 1
    or less (a damped one decays), one that grows gives more. Non-finite values give inf; a
    first part that is all zero gives inf when the last part is not (0 when both are).
    """
    x = np.abs(np.asarray(series, float))
    if len(x) == 0:
        return 0.0
    if not np.isfinite(x).all():
        return math.inf
    q = max(1, round(part * len(x)))
    early, late = x[:q].max(), x[-q:].max()
    if early == 0.0:
        return 0.0 if late == 0.0 else math.inf
    return float(late / early)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"[:300]


def pareto_front(cost: Sequence[float], error: Sequence[float]) -> np.ndarray:
    """Indices of the Pareto-optimal points (lower cost and lower error are better), by cost.

    A point is on the front when no other point is at least as good in both and better in
    one. Non-finite points are never on it.
    """
    c = np.asarray(cost, float)
    e = np.asarray(error, float)
    ok = np.isfinite(c) & np.isfinite(e)
    front = []
    for i in np.flatnonzero(ok):
        dominated = ok & (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        if not dominated.any():
            front.append(i)
    return np.array(sorted(front, key=lambda i: (c[i], e[i])), dtype=int)


def fit_power_law(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Least-squares fit y = a x^p in log-log: returns (p, a)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if len(lx) < 2 or not (np.isfinite(lx).all() and np.isfinite(ly).all()):
        raise ValueError("fit_power_law: expected at least two positive finite points")
    p, log_a = np.polyfit(lx, ly, 1)
    return float(p), float(math.exp(log_a))


def recommend(points: Sequence[dict[str, Any]], target: float, error_key: str = "error",
              cost_key: str = "cost") -> dict[str, Any] | None:
    """The cheapest point whose error is at most ``target`` (None if none reaches it)."""
    good = [p for p in points if np.isfinite(p.get(error_key, np.nan))
            and p[error_key] <= target and np.isfinite(p.get(cost_key, np.nan))]
    return min(good, key=lambda p: p[cost_key]) if good else None
