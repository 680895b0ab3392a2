"""The integrator as one compiled C function per material law.

Which every kernel that shoots calls by its symbol.

numba copies a called function's code into each caller's library and emits
machine code for it again there: the integrator, the largest kernel, was
emitted once for every kernel above it (a dozen in a solve). Called through
:func:`integrate_law` instead, it is compiled once per law as a C function
(``membrane_integrate_<parameter type>``, cached like any kernel) and linked
by name (docs/accuracy-and-speed.md, "Time to first result", has what it
saves).

A kernel compiled for a law's named tuple (the default pairing) calls that
law's function by its symbol. A kernel compiled for a plain array (every
other pairing: one compile of the searches for them all) reads the law's id
from the array once an integration and calls, through a table of function
addresses (the data symbol ``membrane_integrators``), the law's own
integrator: the law's code inlined at every stage as the default's is, where
a dispatch by id at every evaluation cost a third more a shot. Those keep
the sliding disc's code (materials.with_disc), which a law's own leaves out.

:func:`ensure` compiles (or loads) a law's function, registers its symbol
and fills its row of the table; ``Membrane`` calls it for its material before
any kernel runs. A plain array's law whose row is empty integrates nothing:
the call gives NONFINITE_STEP, as an unknown law's NaN did. Run as plain
Python (NUMBA_DISABLE_JIT=1), :func:`integrate_law` is :func:`rk45.integrate`.
"""
import ctypes

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, config, njit, types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

from .materials import PARAMETERS_OF_ID, with_disc
from . import cache
from .layout import N_STATS
from .rk45 import NONFINITE_STEP, integrate

ABI = 3  # the C function's argument list below (cache.py keeps callers' caches in step)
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


WRAPPERS: dict = {}  # parameter type -> the body of its C function: a law's own, and with the disc
for _law_type in PARAMETERS_OF_ID.values():
    WRAPPERS[_law_type] = _wrapper(_law_type)
    WRAPPERS[with_disc(_law_type)] = _wrapper(with_disc(_law_type))
_COMPILED: dict = {}  # parameter type -> its compiled C function

N_LAWS = max(PARAMETERS_OF_ID) + 1
TABLE_SYMBOL = f"membrane_integrators_v{ABI}"
# a plain array's integrators by law id: the address of each law's (with_disc) C function, 0
# until ensure() compiles it; its address is the data symbol kernels read it by
_TABLE = (ctypes.c_uint64 * N_LAWS)()
llvm.add_symbol(TABLE_SYMBOL, ctypes.addressof(_TABLE))


def symbol(law):
    """Give the C symbol of the integrator for parameter type ``law``."""
    return f"membrane_integrate_{law.__name__}_v{ABI}"


def ensure(mat):
    """Compile (or load from the cache) the integrator of mat's law and register it; mat.

    Kernel parameters (a law's named tuple, or a plain array [law id, ...], whose law's row of
    the table it fills), or a named tuple's type. A no-op run as plain Python, and for an
    array whose id is no law's (its integration gives NONFINITE_STEP).
    """
    if config.DISABLE_JIT:
        return
    cache.check_once(integrate)  # (before any caller of the symbols is loaded)
    if isinstance(mat, type):
        law, row = mat, None
    elif isinstance(mat, np.ndarray):
        row = int(mat[0]) if mat.size and np.isfinite(mat[0]) else -1
        if row not in PARAMETERS_OF_ID:
            return
        law = with_disc(PARAMETERS_OF_ID[row])
    else:
        law, row = type(mat), None
    if law not in WRAPPERS:
        raise TypeError(f"no integrator for kernel parameters of type {law}")
    if law not in _COMPILED:
        compiled = cfunc(C_SIGNATURE, cache=True)(WRAPPERS[law])
        llvm.add_symbol(symbol(law), compiled.address)
        _COMPILED[law] = compiled
    if row is not None:
        _TABLE[row] = _COMPILED[law].address


def _law_call(builder, law, mat_v, fnty, args):
    """Call the C function of a law's named tuple ``mat_v`` by its symbol."""
    slot = cgutils.alloca_once_value(builder, mat_v)  # the tuple's floats, in a row
    mat_ptr = builder.bitcast(slot, ir.PointerType(ir.DoubleType()))
    fn = cgutils.get_or_insert_function(builder.module, fnty, symbol(law))
    return builder.call(fn, args(mat_ptr, ir.Constant(ir.IntType(64), len(law._fields))))


def _table_call(builder, mat_ptr, n_mat, fnty, args):
    """Call a plain array's law's C function from the table, by the id in mat_ptr[0].

    NONFINITE_STEP where the id is no law's, the table's row is empty or the array's length
    is not its law's (the C function reads the law's named tuple from the array).
    """
    i64 = ir.IntType(64)
    result = cgutils.alloca_once_value(builder, ir.Constant(i64, NONFINITE_STEP))
    law_d = builder.load(mat_ptr)
    in_range = builder.and_(builder.fcmp_ordered(">=", law_d, ir.Constant(law_d.type, 0.0)),
                            builder.fcmp_ordered("<", law_d, ir.Constant(law_d.type, N_LAWS)))
    with builder.if_then(in_range, likely=True):
        row = builder.fptosi(law_d, i64)
        fields = ir.Constant(i64, -1)
        for code, parameters in PARAMETERS_OF_ID.items():
            fields = builder.select(builder.icmp_signed("==", row, ir.Constant(i64, code)),
                                    ir.Constant(i64, len(parameters._fields)), fields)
        module = builder.module
        try:
            table = module.get_global(TABLE_SYMBOL)
        except KeyError:
            table = ir.GlobalVariable(module, ir.ArrayType(i64, N_LAWS), TABLE_SYMBOL)
        address = builder.load(builder.gep(table, [ir.Constant(ir.IntType(32), 0), row]))
        ready = builder.and_(builder.icmp_unsigned("!=", address, ir.Constant(i64, 0)),
                             builder.icmp_signed("==", n_mat, fields))
        with builder.if_then(ready, likely=True):
            fn = builder.inttoptr(address, fnty.as_pointer())
            builder.store(builder.call(fn, args(mat_ptr, n_mat)), result)
    return builder.load(result)


def _integrate_law(typingctx, problem, x0, x1, y, params, mat, rtol, atol, out_x, out_y,
                   stats):
    by_id = isinstance(mat, types.Array)
    law = None if by_id else getattr(mat, "instance_class", None)
    if not by_id and law not in WRAPPERS:
        raise TypingError(f"integrate_law: kernel parameters of type {mat} have no integrator "
                          "(a law's parameters are its named tuple: Material.parameters())")
    for arg in (y, params, atol, out_x, out_y, stats) + ((mat,) if by_id else ()):
        if not (isinstance(arg, types.Array) and arg.layout == "C"):
            raise TypingError(f"integrate_law: {arg} is not a C-contiguous array")
    if by_id:
        cache.check_once(integrate)  # (the table's rows: ensure() at run time)
    else:
        ensure(law)
    signature = types.int64(problem, x0, x1, y, params, mat, rtol, atol, out_x, out_y, stats)

    def codegen(context, builder, sig, args):
        problem_v, x0_v, x1_v, y_v, params_v, mat_v, rtol_v, atol_v, ox_v, oy_v, st_v = args
        arrays = [context.make_array(sig.args[i])(context, builder, args[i])
                  for i in (3, 4, 7, 8, 9, 10)]
        y_a, p_a, at_a, ox_a, oy_a, st_a = arrays
        double_p = ir.PointerType(ir.DoubleType())
        i64, double = ir.IntType(64), ir.DoubleType()
        fnty = ir.FunctionType(i64, [i64, double, double, double_p, i64, double_p, i64,
                                     double_p, i64, double, double_p, double_p, i64, double_p,
                                     double_p])

        def call_args(mat_ptr, n_mat):
            return [problem_v, x0_v, x1_v, y_a.data, builder.extract_value(y_a.shape, 0),
                    p_a.data, builder.extract_value(p_a.shape, 0), mat_ptr, n_mat, rtol_v,
                    at_a.data, ox_a.data, builder.extract_value(ox_a.shape, 0), oy_a.data,
                    st_a.data]
        if not by_id:
            return _law_call(builder, law, mat_v, fnty, call_args)
        mat_a = context.make_array(sig.args[5])(context, builder, mat_v)
        return _table_call(builder, mat_a.data, builder.extract_value(mat_a.shape, 0), fnty,
                           call_args)
    return signature, codegen


integrate_law = integrate if config.DISABLE_JIT else intrinsic(_integrate_law)  # type: ignore[attr-defined]  # (numba's config is dynamic)
