"""The unified interaction controller: the weighting factors, Algorithm 1's modes, the stiffness schedules, the
compliance law, the energy tank, Franka's robot interface, and an independent float64 NumPy reference of the law."""
