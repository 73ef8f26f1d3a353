"""The reference profiles a channel is compared with: the law of the wall and MKM's DNS.

The law of the wall for a smooth wall, in wall units (z+ = z u_tau/nu, u+ = U/u_tau): the
viscous sublayer u+ = z+ below z+ = 5 and, above z+ = 30, the log law
u+ = ln(z+)/KAPPA + LOG_LAW_B, with the von Karman constant KAPPA = 0.41 and the smooth-wall
constant LOG_LAW_B = 5.5, the values the thesis compares its rigid-wall channel with (section
5.1.1, after eqs. 5.1 and 5.2). The DNS of Moser, Kim & Mansour (1999) at Re_tau = 178.12
gives the mean and the Reynolds stresses through the buffer layer, where no simple law holds;
scaled to another bulk Re (:func:`resolved_wall_gradient`), the mean pressure gradient of a
channel whose walls are resolved.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from coupler.channel.errors import StatsError

__all__ = [
    "KAPPA",
    "LOG_LAW_B",
    "MKM_CITATION",
    "RESOLVED_REYNOLDS",
    "RE_TAU_EXPONENT",
    "MKMReference",
    "load_mkm_chan180",
    "resolved_wall_gradient",
]

#: Log law u+ = ln(z+)/KAPPA + LOG_LAW_B for z+ > 30 over a smooth wall: the von Karman
#: constant 0.41 and the additive constant 5.5, as in the thesis (section 5.1.1).
KAPPA = 0.41
LOG_LAW_B = 5.5


@dataclass(frozen=True)
class MKMReference:
    """Moser, Kim & Mansour (1999) channel at Re_tau = 178.12, in erosim's axes.

    All profiles are in wall units from the wall to the centreline. MKM's wall-normal v is
    erosim's w and MKM's spanwise w is erosim's v; the attributes use erosim's names.

    Attributes
    ----------
    re_tau : float
        178.12.
    z_plus : numpy.ndarray
        Wall distance in wall units.
    u_plus : numpy.ndarray
        Mean streamwise velocity U+.
    uu_plus, vv_plus, ww_plus : numpy.ndarray
        Streamwise, spanwise and wall-normal variances in wall units.
    uw_plus : numpy.ndarray
        Streamwise/wall-normal covariance (negative near the bottom wall).
    """

    re_tau: float
    z_plus: np.ndarray
    u_plus: np.ndarray
    uu_plus: np.ndarray
    vv_plus: np.ndarray
    ww_plus: np.ndarray
    uw_plus: np.ndarray

    @property
    def rms_plus(self) -> np.ndarray:
        """``(n, 3)`` rms of u, v, w in wall units."""
        return np.sqrt(np.column_stack([self.uu_plus, self.vv_plus, self.ww_plus]))


MKM_CITATION = "Moser, Kim & Mansour (1999), Phys. Fluids 11, 943; chan180, Re_tau = 178.12"


def load_mkm_chan180() -> MKMReference:
    """Load the MKM chan180 means and Reynolds stresses shipped in ``coupler/data``.

    Returns
    -------
    MKMReference
    """
    data = resources.files("coupler") / "data"
    with resources.as_file(data / "chan180.means") as path:
        means = np.loadtxt(path, comments="#")
    with resources.as_file(data / "chan180.reystress") as path:
        stress = np.loadtxt(path, comments="#")
    # Columns (coupler/data/README.md): means y/h, y+, U+, ...; reystress y/h, y+,
    # R_uu, R_vv (wall-normal), R_ww (spanwise), R_uv, R_uw, R_vw.
    if not np.allclose(means[:, 1], stress[:, 1]):
        raise StatsError("coupler/data: chan180.means and chan180.reystress grids differ")
    return MKMReference(
        re_tau=178.12,
        z_plus=means[:, 1],
        u_plus=means[:, 2],
        uu_plus=stress[:, 2],
        vv_plus=stress[:, 4],
        ww_plus=stress[:, 3],
        uw_plus=stress[:, 5],
    )


#: the exponent of Re_tau ~ Re_b^0.88 in plane channels (Pope 2000, Turbulent Flows, sec. 7.1:
#: Re_tau = 0.09 Re^0.88, Re on the full height and the bulk velocity, fitted to DNS and
#: experiments)
RE_TAU_EXPONENT = 0.88
#: the bulk Re (on the full height) over which :func:`resolved_wall_gradient` scales MKM's
#: channel: turbulent, and within about a factor 2 of its Re_b 5600
RESOLVED_REYNOLDS = (3000.0, 12000.0)


def resolved_wall_gradient(reynolds_bulk: float) -> dict:
    """The mean pressure gradient G of a channel with resolved walls at ``reynolds_bulk`` (on
    the full height H and the bulk velocity U_b): Re_tau from Moser, Kim & Mansour's chan180
    (Re_tau 178.12 at the Re_b its mean profile integrates to) scaled as Re_b^0.88, and
    G = 2 tau_w / H = 8 Re_tau^2 / Re_b^2 in units of U_b and H.

    Returns ``reynolds_bulk``, ``re_tau``, ``G``, the ``anchor`` (MKM's Re_tau and Re_b),
    ``pope_fit_re_tau`` (0.09 Re_b^0.88) and ``systematic``: Pope's fit's G over this one's,
    less 1, a measure of the scaling's own uncertainty.

    Raises
    ------
    StatsError
        When ``reynolds_bulk`` lies outside :data:`RESOLVED_REYNOLDS`.
    """
    low, high = RESOLVED_REYNOLDS
    if not low <= reynolds_bulk <= high:
        raise StatsError(f"bulk Re {reynolds_bulk:g}: the resolved wall's G scales Moser, Kim & "
                         f"Mansour's turbulent channel (Re_b 5600) as Re_b^0.88, kept to "
                         f"{low:g}-{high:g}; compare with body-fitted walls instead")
    mkm = load_mkm_chan180()
    zeta = mkm.z_plus / mkm.re_tau  # y / h, wall to centreline
    u_bulk = np.trapezoid(mkm.u_plus, zeta) / zeta[-1]
    re_b_mkm = 2 * mkm.re_tau * u_bulk
    re_tau = mkm.re_tau * (reynolds_bulk / re_b_mkm) ** RE_TAU_EXPONENT
    pope = 0.09 * reynolds_bulk**RE_TAU_EXPONENT
    return {"reynolds_bulk": reynolds_bulk, "re_tau": re_tau, "G": 8 * re_tau**2 / reynolds_bulk**2,
            "anchor": {"re_tau": mkm.re_tau, "reynolds_bulk": re_b_mkm},
            "pope_fit_re_tau": pope, "systematic": (pope / re_tau) ** 2 - 1.0}
