"""The model's compiled core (numba, ``@njit(cache=True)``).

The integrator, the right-hand sides, the material and contact laws, root searches, the shooting
modes, the cold-start surface and table columns. Kernels return status codes (status.py); the
Python API around them raises. Private to membrane: nothing outside the package imports them.
"""
