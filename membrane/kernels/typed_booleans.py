"""Typed constants for the kernels' boolean arguments.

numba types a literal True or False passed to a compiled function by its
value, and compiles one copy of the callee for each (solve_load twice, for
its warm and cold callers); these are typed by their type alone, so every
caller shares one compile. Integer ids are numpy integers for the same
reason (equations.PROBLEM_*, cold_start's layers).
"""
import numpy as np

TRUE = np.bool_(True)
FALSE = np.bool_(False)
