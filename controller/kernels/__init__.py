"""The controller's compiled code (numba): the interpolant's bicubic Hermite evaluation.

Private to the package; controller.control.interpolant wraps it.
"""
