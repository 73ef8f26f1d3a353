"""Bond-based peridynamics (PMB) solid solver with damage, in numba."""
