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

:class:`PythonFirst` is for a kernel Python calls now and then or thousands of times: its
Python copy until compiling pays, the compiled kernel from the first call where numba's cache
already holds it.
"""
import atexit
import os
import types

from numba.core.dispatcher import Dispatcher

from .cache import in_cache, write_whole

KERNELS = "membrane.kernels."
_COPIES: dict = {}


def as_python(kernel, keep=(), swap=None):
    """Give ``kernel`` (a numba dispatcher or a function of membrane.kernels) as Python.

    Its callees among the module's globals as Python too, but for the dispatchers in ``keep``,
    which stay compiled, and the keys of ``swap`` (a dict of dispatchers), whose values the
    copies call instead (a :class:`PythonFirst` of the same kernel, say). (Under
    NUMBA_DISABLE_JIT there are no dispatchers: the copies are of Python that was Python
    already, and change nothing.)
    """
    swap = {k: k for k in keep} | dict(swap or {})
    return _copy(kernel, swap, frozenset(swap.items()))


def _copy(function, swap, key_of_swap):
    if isinstance(function, Dispatcher):
        if function in swap:
            return swap[function]
        function = function.py_func
    elif not (isinstance(function, types.FunctionType)
              and function.__module__.startswith(KERNELS)):
        return function
    key = (function, key_of_swap)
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
            names[name] = _copy(value, swap, key_of_swap)
    return copy


class PythonFirst:
    """A kernel called from Python, run as its Python copy until compiling it pays.

    The compiled kernel from the first call if numba's cache holds it for that call's argument
    types (a load takes milliseconds). Else the Python copy (:func:`as_python`, the dispatchers
    in ``keep`` compiled) until ``calls`` calls have run as Python, counted in this process and
    in earlier ones on the same cache (a file beside numba's, ``<kernel>.python-calls``,
    written at exit), then the compiled kernel, which compiles then. For a kernel whose
    compile costs seconds and whose copy a fraction of a millisecond more a call, around a
    compiled integration: a first command that calls it a few hundred times does not wait for
    its compile, and however it is called, it runs compiled once ``calls`` calls have cost
    that fraction each. The answers are the same either way (as_python's).
    """

    def __init__(self, kernel, keep=(), calls=1000):
        self.kernel = kernel
        self.python = as_python(kernel, keep)
        self.calls = calls
        self._counts: dict = {}  # the arguments' types -> calls counted so far
        self._python_calls = 0  # run as Python in this process
        try:
            self.count_file = os.path.join(
                kernel._cache._cache_path,
                f"{kernel.py_func.__module__.rsplit('.', 1)[-1]}.{kernel.__name__}.python-calls")
        except AttributeError:  # plain Python (NUMBA_DISABLE_JIT): never run as a copy
            self.count_file = None

    def __call__(self, *args):
        """Run the kernel, compiled or as Python (:meth:`route`), with ``args``."""
        return self.route(args)(*args)

    def route(self, args):
        """Give the compiled kernel or its Python copy, whichever runs ``args`` now."""
        kind = tuple(map(type, args))  # (a law's named tuple, or a plain array, among them)
        n = self._counts.get(kind)
        if n is None:  # this kind's first call: numba's cache, then earlier processes' count
            n = self.calls if in_cache(self.kernel, *args) else self._earlier_calls()
        if n >= self.calls:
            self._counts[kind] = self.calls
            return self.kernel
        self._counts[kind] = n + 1
        if self._python_calls == 0:
            atexit.register(self.save_count)
        self._python_calls += 1
        return self.python

    def _earlier_calls(self) -> int:
        """Give the calls earlier processes ran as Python (0 where none are on record)."""
        try:
            with open(self.count_file) as fh:
                return max(int(fh.read().strip()), 0)
        except (OSError, TypeError, ValueError):
            return 0

    def save_count(self) -> None:
        """Add this process's Python calls to the count on record.

        Written whole (a temporary file renamed), where the cache folder is writable; where it
        is not, each process counts alone.
        """
        if not self._python_calls or self.count_file is None:
            return
        total = self._earlier_calls() + self._python_calls
        self._python_calls = 0
        try:
            write_whole(self.count_file, f"{total}\n")
        except OSError:
            pass
