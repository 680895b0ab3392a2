"""Runnable studies built on the model and the controller.

What accuracy costs in time (``bench accuracy``), the paper's figures and docs/validation.md
(``figures``), the validity map, and the closed loop's, the friction's and the interpolant's
studies (``python -m membrane_actuator.studies.NAME``).
"""
