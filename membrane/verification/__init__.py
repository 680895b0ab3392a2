"""Second methods the model is checked against.

The total potential energy of a polyline (energy_oracle, no code shared with the solver) and load
control inside windows of three equilibria against the path solve (window_check).
"""
