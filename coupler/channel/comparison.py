"""How far a channel's wall-unit profiles are from Moser, Kim & Mansour's DNS.

Per wall (bottom, top and the two folded), in wall units: the largest relative deviation of
u+ from MKM's U+ over the cells with z+ up to a limit (MKM interpolated linearly at the
case's z+), and the peak of u_rms+ (refined by a parabola through the largest cell value and
its neighbours) with its relative deviation from MKM's peak.

Wall units need a u_tau, and a channel has two: the wall fit's (``u_tau``, the second-order
wall gradient of the mean profile) and the momentum balance's (``u_tau_pressure_gradient`` =
sqrt(G h), free of any fit, what OpenFOAM's first-cell stress agrees with and what the README's
u+ deviation uses; 11 % lower than the fit's on the rigid benchmark). The u+ deviation is
given with each: ``u_plus_max_rel_dev`` (fit) and ``u_plus_max_rel_dev_balance``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from coupler.channel.reference import MKM_CITATION, MKMReference, load_mkm_chan180
from coupler.channel.statistics import ChannelStatistics
from coupler.channel.walls import WallStatistics

__all__ = ["compare_with_mkm"]


def _peak(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Location and value of the maximum of y(x), refined by a parabola through 3 points."""
    i = int(np.argmax(y))
    if 0 < i < y.size - 1:
        a, b, c = np.polyfit(x[i - 1 : i + 2], y[i - 1 : i + 2], 2)
        if a < 0:
            x_peak = -b / (2 * a)
            return float(x_peak), float(np.polyval([a, b, c], x_peak))
    return float(x[i]), float(y[i])


def _u_plus_deviation(z_plus: np.ndarray, u_plus: np.ndarray, reference: MKMReference,
                      z_plus_max: float) -> tuple[int, float, float]:
    """(points, largest |u+ - U+_MKM| / U+_MKM, its z+) over z+ <= z_plus_max."""
    mask = (z_plus <= z_plus_max) & (z_plus <= reference.z_plus[-1])
    if not mask.any():
        return 0, float("nan"), float("nan")
    expected = np.interp(z_plus[mask], reference.z_plus, reference.u_plus)
    deviation = np.abs(u_plus[mask] - expected) / expected
    worst = int(np.argmax(deviation))
    return int(mask.sum()), float(deviation[worst]), float(z_plus[mask][worst])


def _compare_wall(wall: WallStatistics, reference: MKMReference, z_plus_max: float) -> dict:
    """Deviation of one wall's profile from the reference, in the wall fit's units and in the
    momentum balance's (NaN where G was not recorded)."""
    n, dev, z_at = _u_plus_deviation(wall.z_plus, wall.u_plus, reference, z_plus_max)
    result: dict[str, Any] = {"n_points": n, "u_plus_max_rel_dev": dev, "z_plus_at_max_dev": z_at}
    balance = wall.u_tau_pressure_gradient
    if balance is not None and math.isfinite(balance) and balance > 0:
        ratio = balance / wall.u_tau  # the same profile in the balance's wall units
        _, dev, z_at = _u_plus_deviation(wall.z_plus * ratio, wall.u_plus / ratio, reference,
                                         z_plus_max)
    else:
        dev = z_at = float("nan")
    result["u_plus_max_rel_dev_balance"] = dev
    result["z_plus_at_max_dev_balance"] = z_at
    _, ref_peak = _peak(reference.z_plus, reference.rms_plus[:, 0])
    z_peak, peak = _peak(wall.z_plus, wall.rms_plus[:, 0])
    result["u_rms_plus_peak"] = peak
    result["z_plus_at_u_rms_peak"] = z_peak
    result["u_rms_peak_rel_dev"] = (peak - ref_peak) / ref_peak
    return result


def compare_with_mkm(
    stats: ChannelStatistics,
    z_plus_max: float = 30.0,
    reference: MKMReference | None = None,
) -> dict[str, Any]:
    """Compare the mean and u_rms profiles with Moser, Kim & Mansour in wall units.

    Parameters
    ----------
    stats : ChannelStatistics
    z_plus_max : float
        The mean-profile comparison covers cells with z+ <= z_plus_max.
    reference : MKMReference, optional
        Defaults to :func:`load_mkm_chan180`.

    Returns
    -------
    dict
        ``walls``: for ``bottom``, ``top`` and ``both`` (folded profile), the largest
        ``|u+ - U+_MKM(z+)|/U+_MKM`` for z+ <= z_plus_max (MKM interpolated linearly at the
        case's z+), where it occurs, the same in the momentum balance's wall units
        (``..._balance``), and the u_rms+ peak (parabola through the largest cell
        value and its neighbours), its z+ and its signed relative deviation from MKM's peak;
        ``u_plus_max_rel_dev_mean`` and ``u_rms_peak_rel_dev_mean``: the bottom/top mean;
        the reference peak and citation.
    """
    reference = reference or load_mkm_chan180()
    walls = {
        wall.name: _compare_wall(wall, reference, z_plus_max)
        for wall in (stats.walls["bottom"], stats.walls["top"], stats.both_walls)
    }
    ref_z, ref_peak = _peak(reference.z_plus, reference.rms_plus[:, 0])
    return {
        "reference": MKM_CITATION,
        "z_plus_max": z_plus_max,
        "reference_u_rms_plus_peak": ref_peak,
        "reference_z_plus_at_u_rms_peak": ref_z,
        "walls": walls,
        "u_plus_max_rel_dev_mean": 0.5
        * (walls["bottom"]["u_plus_max_rel_dev"] + walls["top"]["u_plus_max_rel_dev"]),
        "u_plus_max_rel_dev_balance_mean": 0.5
        * (walls["bottom"]["u_plus_max_rel_dev_balance"]
           + walls["top"]["u_plus_max_rel_dev_balance"]),
        "u_rms_peak_rel_dev_mean": 0.5
        * (walls["bottom"]["u_rms_peak_rel_dev"] + walls["top"]["u_rms_peak_rel_dev"]),
    }
