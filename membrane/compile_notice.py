"""Say when a kernel compiles for this processor: what it serves and about how long.

numba compiles a kernel the first time it meets its argument types, and a
kernel that is not in its on-disk cache yet (a new install, a new law, a
mode not used before) costs from a few seconds to about half a minute of
CPU on 2 cores. A listener on numba's ``numba:compile`` event, which a load
from the cache never triggers, logs one line the first time anything
compiles under each *what* (the solver for a law and contact law, the
inverse solve, a table's columns, ...) on the logger ``membrane.compile``,
at WARNING so that Python shows it with no logging set up; silence it with
``logging.getLogger("membrane.compile").setLevel(logging.ERROR)``. The
command line prints it as its own line on stderr. Nothing is said when
nothing compiles.
"""
from __future__ import annotations

import logging
import threading

LOG = logging.getLogger("membrane.compile")

# CPU seconds each compiles on an empty cache, on the development machine's 2 cores
# (benchmarks/startup.py, 2026-12-17 and 2026-12-21: its "compiling" column; measured, and
# slower on a loaded or smaller machine: the notice says "about"). The inverse and force
# solves share one kernel since issue 40 (Newton from the surface): whichever comes first
# compiles it, 2.8 s on a loaded machine; the nested searches compile only where needed.
# A table's columns from the surface (2026-12-21): 3 s after an inverse solve, 7.7 s when
# they compile that kernel too; by continuation (no surface, heavy loads) about 10 s; a
# forward table's, after a solve, 3.3 s. The solver's bracketed search compiles apart from its
# Newton from the surface since 2026-12-24, when a solve first hands over to it (a state off
# the surface, a Newton step in doubt): 4.0 s on a loaded machine, the solver's 15 s down to 11.
# Since 2026-12-25 a first solve runs that Newton as Python over the compiled shot (PythonFirst,
# kernels/as_python.py): 6.0 s of compiling (11:53 UTC, a machine a third slower than quiet)
ESTIMATE_S = {"the solver": 6.0, "the bracketed search": 4.0, "the inverse solve": 3.0,
              "the force solve": 3.0, "a table's columns": 5.0, "a table's columns by continuation": 10.0,
              "a forward table's columns": 3.0, "the controller's interpolant": 2.0}

# what a kernel compiled outside any labelled block serves, by its module
BY_MODULE = {"interpolant": "the controller's interpolant"}

_LOCK = threading.Lock()
_labels: list[tuple[str, str]] = []  # (what, detail) compiling now (process-wide: a
_said: set[tuple[str, str]] = set()  # table's worker threads compile under its label too)
_depth = threading.local()  # a compile inside a compile is part of it
_installed = False


def install() -> None:
    """Register the listener with numba, once (where numba compiles at all).

    Called where the compiled kernels are imported (the model, the tables, the
    controller's interpolant): a kernel compiles only after that.
    """
    global _installed
    with _LOCK:
        if _installed:
            return
        _installed = True
    from numba.core import config, event
    if getattr(config, "DISABLE_JIT", False):
        return

    class Listener(event.Listener):
        def on_start(self, ev) -> None:
            depth = getattr(_depth, "n", 0)
            _depth.n = depth + 1
            if depth == 0:
                _announce(ev)

        def on_end(self, ev) -> None:
            _depth.n = max(getattr(_depth, "n", 1) - 1, 0)

    event.register("numba:compile", Listener())


def _announce(ev) -> None:
    """Log the first outermost compile under the current label (or its module)."""
    label = _labels[-1] if _labels else None
    if label is None:
        dispatcher = (ev.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if module.split(".")[0] not in ("membrane", "controller"):
            return  # numba's own, a part of something of ours (said where it is labelled)
        name = module.rsplit(".", 1)[-1]
        label = (BY_MODULE.get(name, f"the {name or 'package'} kernels"), "")
    with _LOCK:
        if label in _said:
            return
        _said.add(label)
    what, detail = label
    seconds = ESTIMATE_S.get(what)
    how_long = f": about {seconds:g} s" if seconds is not None else ""
    LOG.warning("compiling %s for this processor, once%s (%snumba's cache keeps it)",
                what, how_long, f"{detail}; " if detail else "")


class compiling:
    """Label what compiles inside a block (``with compiling("the inverse solve", ...)``).

    Parameters
    ----------
    what : str
        What the block's kernels serve; a key of ``ESTIMATE_S`` where one applies
        (its figure is the notice's "about").
    detail : str, optional
        What makes this compile its own (the law and contact law): said in brackets,
        and one notice each.
    """

    __slots__ = ("label",)

    def __init__(self, what: str, detail: str = "") -> None:
        self.label = (what, detail)

    def __enter__(self) -> compiling:
        """Make the label current."""
        _labels.append(self.label)
        return self

    def __exit__(self, *exc) -> None:
        """Restore the label before it."""
        _labels.pop()
