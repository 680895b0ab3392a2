"""A kernel run as Python, down to the compiled kernels it names, compiling nothing else.

A call from Python of a kernel nobody has compiled yet costs its compile, and its callees':
about half a second for the contact law's edge state a profile reads once per state
(equilibrium.shape), where the arithmetic itself takes microseconds. :func:`as_python` gives
the same code as Python: a copy of the kernel's own function whose globals name the Python
copies of its callees in turn (kernels and the plain Python functions of these modules,
such as the laws' dispatch by id), except the kernels in ``keep``, which stay compiled (an
integration: Python would run it a thousand times slower). Same source, the same operations
in the same order: the results are the compiled kernel's, to the last bit where numba's math
library agrees with Python's (tests/test_kernels_as_python.py). A copy reads its module's globals
when it is made, as numba freezes them when it compiles: a global rebound later is not seen
(a mutable one, a dict filled later, is).
"""
import types

from numba.core.dispatcher import Dispatcher

KERNELS = "membrane.kernels."
_COPIES: dict = {}


def as_python(kernel, keep=()):
    """Give ``kernel`` (a numba dispatcher or a function of membrane.kernels) as Python.

    Its callees among the module's globals as Python too, but for the dispatchers in ``keep``.
    (Under NUMBA_DISABLE_JIT there are no dispatchers: the copies are of Python that was Python
    already, and change nothing.)
    """
    keep = frozenset(keep)
    return _copy(kernel, keep)


def _copy(function, keep):
    if isinstance(function, Dispatcher):
        if function in keep:
            return function
        function = function.py_func
    elif not (isinstance(function, types.FunctionType)
              and function.__module__.startswith(KERNELS)):
        return function
    key = (function, keep)
    copy = _COPIES.get(key)
    if copy is not None:
        return copy
    names = dict(function.__globals__)
    copy = types.FunctionType(function.__code__, names, function.__name__,
                              function.__defaults__, function.__closure__)
    copy.__kwdefaults__ = function.__kwdefaults__
    copy.__doc__ = function.__doc__
    _COPIES[key] = copy  # before its callees: a kernel that calls itself finds its copy
    for name in function.__code__.co_names:
        value = names.get(name)
        if value is not None:
            names[name] = _copy(value, keep)
    return copy
