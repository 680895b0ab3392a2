"""What users build on the model.

The membrane for a load and a stroke (design), a law's constants from test data (fitting), stacked
actuators (stack) and the solid FE cross-check (solid_fe, felupe: an optional extra).
"""
