"""The immersed wall's checks: how the plate's immersed-boundary wall compares with a rigid one.

- :mod:`~coupler.immersed_wall.budget`: the box's streamwise momentum budget of a plate case
  (the plate's stress, the walls', the bottom wall's share, the fluid inside the plate per cell
  layer), at its written times and per solver step;
- :mod:`~coupler.immersed_wall.at_rest`: ``erosim wall``, a scene's plate held at rest under its
  own flow against the same run's rigid top wall;
- :mod:`~coupler.immersed_wall.gradient`: two channels of one fluid compared through their mean
  pressure gradients G (immersed walls against body-fitted ones), and the fluid inside two
  plates per layer;
- :mod:`~coupler.immersed_wall.pair`: ``erosim wall --reference body-fitted``, the two channels
  derived from a scene and run.
- :mod:`~coupler.immersed_wall.laminar_plate`, :mod:`~coupler.immersed_wall.budget_plate`: the
  laminar verification cases of a rigid plate and of each forcing's budget, shared by their
  tests and ``benchmarks/fluid_checks.py``.
"""
