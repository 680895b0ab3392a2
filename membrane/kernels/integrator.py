"""The integrator as one compiled C function per material law.

Which every kernel that shoots calls by its symbol.

numba copies a called function's code into each caller's library and emits
machine code for it again there: the integrator, the largest kernel, was
emitted once for every kernel above it (a dozen in a solve). Called through
:func:`integrate_law` instead, it is compiled once per law as a C function
(``membrane_integrate_<parameter type>``, cached like any kernel) and linked
by name (docs/accuracy-and-speed.md, "Time to first result", has what it
saves).

:func:`ensure` compiles (or loads) a law's function and registers its
symbol; ``Membrane`` calls it for its material before any kernel runs, and
the intrinsic calls it while a caller compiles. Run as plain Python
(NUMBA_DISABLE_JIT=1), :func:`integrate_law` is :func:`rk45.integrate`.
"""
import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, config, njit, types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

from .materials import LAWS
from . import cache
from .layout import N_STATS
from .rk45 import integrate

ABI = 2  # the C function's argument list below (cache.py keeps callers' caches in step)
_PTR = types.CPointer(types.float64)
# (problem, x0, x1, y, n, params, n_params, mat, n_mat, rtol, atol, out_x, n_out, out_y, stats)
C_SIGNATURE = types.int64(types.int64, types.float64, types.float64, _PTR, types.intp, _PTR,
                          types.intp, _PTR, types.intp, types.float64, _PTR, _PTR, types.intp,
                          _PTR, _PTR)


@njit(cache=True, inline="always")
def _run(problem, x0, x1, y_p, n, params_p, n_params, mat, rtol, atol_p, out_x_p, n_out,
         out_y_p, stats_p):
    """integrate() on the C function's pointers, the law's parameters built."""
    return integrate(problem, x0, x1, carray(y_p, (n,)), carray(params_p, (n_params,)), mat,
                     rtol, carray(atol_p, (n,)), carray(out_x_p, (n_out,)),
                     carray(out_y_p, (n_out, n)), carray(stats_p, (N_STATS,)))


@intrinsic
def _parameters_at(typingctx, pointer, parameters):
    """Return the law's named tuple of floats at ``pointer``.

    The inverse of the intrinsic below, which passes the tuple's slot as a double pointer.
    """
    cls = parameters.instance_class
    tuple_type = types.NamedUniTuple(types.float64, len(cls._fields), cls)

    def codegen(context, builder, sig, args):
        slot = builder.bitcast(args[0], context.get_value_type(tuple_type).as_pointer())
        return builder.load(slot)
    return tuple_type(pointer, parameters), codegen


def _wrapper(parameters):
    """Return the C function's body for one law (decorated on first use: ensure)."""
    def integrate(problem, x0, x1, y, n, params, n_params, mat, n_mat, rtol, atol, out_x, n_out,
                  out_y, stats):
        return _run(problem, x0, x1, y, n, params, n_params, _parameters_at(mat, parameters),
                    rtol, atol, out_x, n_out, out_y, stats)
    integrate.__name__ = integrate.__qualname__ = f"integrate_{parameters.__name__}"
    return integrate


def _integrate_any(problem, x0, x1, y, n, params, n_params, mat, n_mat, rtol, atol,
                   out_x, n_out, out_y, stats):
    """Every law at once, chosen by the id in a plain array (the shared compile)."""
    return _run(problem, x0, x1, y, n, params, n_params, carray(mat, (n_mat,)), rtol, atol, out_x,
                n_out, out_y, stats)


ANY = "any"  # the key of the plain array's integrator
WRAPPERS: dict = {parameters: _wrapper(parameters) for _, parameters, _ in LAWS}  # one a law
WRAPPERS[ANY] = _integrate_any
_COMPILED: dict = {}  # parameter type -> its compiled C function


def symbol(law):
    """Give the C symbol of ``law``'s integrator."""
    return f"membrane_integrate_{law if law == ANY else law.__name__}_v{ABI}"


def ensure(mat):
    """Compile (or load from the cache) the integrator of mat's law and register its symbol; mat.

    Kernel parameters (a named tuple, or a plain array for the shared compile), or their type.
    A no-op run as plain Python.
    """
    if isinstance(mat, (type, str)):
        law = mat
    else:
        law = ANY if isinstance(mat, np.ndarray) else type(mat)
    if config.DISABLE_JIT or law in _COMPILED:
        return
    cache.check_once(integrate)  # (before any caller of the symbols is loaded)
    if law not in WRAPPERS:
        raise TypeError(f"no integrator for kernel parameters of type {law}")
    compiled = cfunc(C_SIGNATURE, cache=True)(WRAPPERS[law])
    llvm.add_symbol(symbol(law), compiled.address)
    _COMPILED[law] = compiled


def _integrate_law(typingctx, problem, x0, x1, y, params, mat, rtol, atol, out_x, out_y,
                   stats):
    law = ANY if isinstance(mat, types.Array) else getattr(mat, "instance_class", None)
    if law not in WRAPPERS:
        raise TypingError(f"integrate_law: kernel parameters of type {mat} have no integrator "
                          "(a law's parameters are its named tuple: Material.parameters())")
    for arg in (y, params, atol, out_x, out_y, stats) + ((mat,) if law == ANY else ()):
        if not (isinstance(arg, types.Array) and arg.layout == "C"):
            raise TypingError(f"integrate_law: {arg} is not a C-contiguous array")
    ensure(law)
    signature = types.int64(problem, x0, x1, y, params, mat, rtol, atol, out_x, out_y, stats)

    def codegen(context, builder, sig, args):
        problem_v, x0_v, x1_v, y_v, params_v, mat_v, rtol_v, atol_v, ox_v, oy_v, st_v = args
        arrays = [context.make_array(sig.args[i])(context, builder, args[i])
                  for i in (3, 4, 7, 8, 9, 10)]
        y_a, p_a, at_a, ox_a, oy_a, st_a = arrays
        double_p = ir.PointerType(ir.DoubleType())
        i64, double = ir.IntType(64), ir.DoubleType()
        if law == ANY:
            mat_a = context.make_array(sig.args[5])(context, builder, mat_v)
            mat_ptr, n_mat = mat_a.data, builder.extract_value(mat_a.shape, 0)
        else:
            slot = cgutils.alloca_once_value(builder, mat_v)  # the tuple's floats, in a row
            mat_ptr = builder.bitcast(slot, double_p)
            n_mat = ir.Constant(i64, len(mat))
        fnty = ir.FunctionType(i64, [i64, double, double, double_p, i64, double_p, i64,
                                     double_p, i64, double, double_p, double_p, i64, double_p,
                                     double_p])
        fn = cgutils.get_or_insert_function(builder.module, fnty, symbol(law))
        return builder.call(fn, [problem_v, x0_v, x1_v, y_a.data,
                                 builder.extract_value(y_a.shape, 0), p_a.data,
                                 builder.extract_value(p_a.shape, 0), mat_ptr, n_mat, rtol_v,
                                 at_a.data, ox_a.data, builder.extract_value(ox_a.shape, 0),
                                 oy_a.data, st_a.data])
    return signature, codegen


integrate_law = integrate if config.DISABLE_JIT else intrinsic(_integrate_law)  # type: ignore[attr-defined]  # (numba's config is dynamic)
