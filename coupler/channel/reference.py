"""The reference profiles a channel is compared with: the law of the wall and MKM's DNS.

The law of the wall for a smooth wall, in wall units (z+ = z u_tau/nu, u+ = U/u_tau): the
viscous sublayer u+ = z+ below z+ = 5 and, above z+ = 30, the log law
u+ = ln(z+)/KAPPA + LOG_LAW_B, with the von Karman constant KAPPA = 0.41 and the smooth-wall
constant LOG_LAW_B = 5.5, the values the thesis compares its rigid-wall channel with (section
5.1.1, after eqs. 5.1 and 5.2). The DNS of Moser, Kim & Mansour (1999) at Re_tau = 178.12
gives the mean and the Reynolds stresses through the buffer layer, where no simple law holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from coupler.channel.errors import StatsError

__all__ = ["KAPPA", "LOG_LAW_B", "MKM_CITATION", "MKMReference", "load_mkm_chan180"]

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
