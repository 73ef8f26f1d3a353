"""The thesis's results that erosim's reports and records compare with, each with where the
thesis states it (chapter 5; its Table 4.1 scene, 96 cells per channel height).

These are the thesis's outcomes. Its inputs (Table 4.1's material, scales and lattice) are the
scenes' (``workflows/scenes/thesis.toml``) and the schema's defaults.
"""

from __future__ import annotations

__all__ = ["CELLS_PER_HEIGHT", "CRITICAL_STRETCH", "DETACHMENT_TO_1000_ERODED_S", "ERODED_BY_END", "FIRST_BONDS_DIRECTION",
           "FIRST_BROKEN_BOND_S", "FIRST_DETACHMENT_S", "K_D", "PEAK_STRESS_RATIO", "SHEAR_STRENGTH_PA", "SOLID_LAYERS",
           "STRESS_RATIO_BEFORE_RUPTURE", "TAU_C", "WHERE_IT_ERODES"]

#: tau_w of the elastic wall over the rigid wall's before rupture, (5.6) in 5.1.1
STRESS_RATIO_BEFORE_RUPTURE = 0.96
#: the rare events' streamwise stress, elastic over rigid wall: "almost doubled" (5.1.2)
PEAK_STRESS_RATIO = 2.0
#: the shear strength tau* [Pa], (5.8) in 5.1.3
SHEAR_STRENGTH_PA = 1.716
#: the critical stretch of Table 4.1's material on its lattice (continuum calibration, m = 2):
#: not printed by the thesis, but E s0 / 3 with it is (5.8)'s tau* to 0.2 %
#: (:mod:`coupler.report.damage`)
CRITICAL_STRETCH = 0.1028
#: the first broken bonds [s after the solid started]: continuous damage from about 2.4 s,
#: read from the damage curve of figure 5.8
FIRST_BROKEN_BOND_S = 2.4
#: the direction of the first broken bonds at the surface, erosion starting as shear fracture
#: (5.1.3, figure 5.9)
FIRST_BONDS_DIRECTION = "diagonal to the flow"
#: the first rupture, a particle detached [s after the solid started] (5.1.3)
FIRST_DETACHMENT_S = 4.72
#: from the first detachment to 1000 eroded particles [s] (5.2.1)
DETACHMENT_TO_1000_ERODED_S = 2.7
#: the particles eroded by the run's end, and that end [s] (5.2.1)
ERODED_BY_END = (48210, 12.95)
#: where the plate erodes (5.2.1, 5.2.2)
WHERE_IT_ERODES = "at the surface, two erosion channels"
#: the critical shear stress and its standard error [Pa], (5.12) in 5.3
TAU_C = (1.84, 0.34)
#: the erosion coefficient and its standard error [m^2 s/kg], (5.12) in 5.3
K_D = (7.59e-5, 1.95e-5)
#: the fluid's resolution: cells per channel height (Table 4.1)
CELLS_PER_HEIGHT = 96
#: the plate's particle layers: free + anchored (Table 4.1)
SOLID_LAYERS = "12 + 2"
