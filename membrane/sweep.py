"""Many states at once, as a table: what a notebook wants from the model.

Membrane.sweep takes two of pressure, force and height (scalars or arrays
that broadcast, SI units) and returns a pandas DataFrame, one row per
state in C order of the broadcast shape. A state without an equilibrium is
a row with its status and NaN values, not an exception; a value that is not
a number, negative or infinite is refused before any solve, naming it.
"""
import math

import numpy as np

from .errors import InvalidInputError, NoEquilibriumError, SolverError

# the two given quantities -> the method that solves for the third
MODES: dict[tuple[str, ...], str] = {("pressure", "force"): "solve", ("height", "force"): "pressure_for",
         ("height", "pressure"): "force_for"}
COLUMNS = ("pressure_pa", "force_n", "height_m", "plate_height_m", "stretch0",
           "contact_radius_m", "volume_m3", "status")
# a state's status as a table's node's (membrane.tables.STATUS_NAMES, which is
# not imported: the tables import the model, whose sweep this is)
STATUSES = ("ok", "not_lifted", "unreachable", "failed")


def _checked(name, value):
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} = {value!r}: not numbers") from None
    bad = ~(np.isfinite(array) & (array >= 0.0))
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f"[{', '.join(map(str, index))}]" if array.ndim else ""
        raise InvalidInputError(f"{name}{where} = {float(array[index])!r}: must be finite and >= 0")
    return array


def sweep(membrane, pressure: float | None = None, force: float | None = None,
          height: float | None = None):
    """Return the states of membrane at every combination of two broadcast inputs.

    (pressure, force) solves for the height, (height, force) for the pressure, (height,
    pressure) for the force. pressure_for starts each state from the one before it
    (continuation). Load control starts each from the cold-start surface, one integration, as
    solve does. force_for starts cold too, from the cold-start surface where it applies (two or
    three integrations since issue 40; before it, its warm Newton stopped on the shooting
    residual and was seen to leave 1.3e-8 of the force where the cold search left 2e-10).
    """
    given = {k: v for k, v in (("height", height), ("pressure", pressure), ("force", force))
             if v is not None}
    mode = MODES.get(tuple(given))
    if mode is None:
        raise InvalidInputError(f"sweep: give two of pressure, force and height, not "
                                f"{', '.join(given) or 'none'}")
    arrays = {k: _checked(k, v) for k, v in given.items()}
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        raise InvalidInputError("sweep: " + " and ".join(f"{k} of shape {a.shape}" for k, a in
                                                         arrays.items()) +
                                " do not broadcast") from None
    flat = [np.broadcast_to(a, shape).ravel() for a in arrays.values()]
    solve = getattr(membrane, mode)
    rows, guess = [], None
    for values in zip(*flat):
        try:
            eq = (solve(*values, guess=guess, warn=False) if mode == "pressure_for"
                  else solve(*values, warn=False))
        except (NoEquilibriumError, SolverError) as exc:
            named = dict(zip(given, values))  # the given inputs in their columns, NaN the rest
            rows.append(tuple(named.get(k, math.nan) for k in ("pressure", "force", "height"))
                        + (math.nan,) * 4
                        + ("unreachable" if isinstance(exc, NoEquilibriumError) else "failed",))
            guess = None
            continue
        rows.append((eq.pressure, eq.force, eq.height, eq.plate_height, eq.stretch0,
                     eq.contact_radius, eq.volume, "ok" if eq.lifted else "not_lifted"))
        guess = eq if eq.lifted else None
    import pandas as pd
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    frame["status"] = pd.Categorical(frame["status"], categories=list(STATUSES))
    return frame


def sweep_channels(membranes, names=None, pressure=None, force=None, height=None):
    """Return one state a membrane: row k is ``membranes[k]``'s at its own two inputs.

    An array's channels (several membranes, each its own geometry and material) asked
    together, as :func:`sweep` asks one membrane: two of ``pressure`` (Pa), ``force`` (N)
    and ``height`` (m), each one value a membrane or a scalar for all, solved for the third.

    Parameters
    ----------
    membranes : sequence of Membrane
        One a channel.
    names : sequence of str, optional
        The channels' names (default: "0", "1", ...), the ``channel`` column.
    pressure, force, height : float or array_like, two of them
        One value a membrane, or one for all.

    Returns
    -------
    pandas.DataFrame
        One row a membrane: ``channel`` and :func:`sweep`'s columns.

    Examples
    --------
    >>> from membrane import Membrane, sweep_channels
    >>> fingers = [Membrane(0.015, 0.002), Membrane(0.010, 0.002)]
    >>> frame = sweep_channels(fingers, ["thumb", "middle"], height=[0.008, 0.006],
    ...                        force=[1.0, 0.6])
    >>> list(frame.channel), [round(p) for p in frame.pressure_pa]
    (['thumb', 'middle'], [7601, 12190])
    """
    import pandas as pd
    membranes = list(membranes)
    names = [str(k) for k in range(len(membranes))] if names is None else \
        [str(n) for n in names]
    if not membranes or len(names) != len(membranes):
        raise InvalidInputError(f"sweep_channels: {len(names)} names for {len(membranes)} "
                                "membranes (one each)")
    given = {k: v for k, v in (("pressure", pressure), ("force", force), ("height", height))
             if v is not None}
    per = {}
    for key, value in given.items():
        array = _checked(key, value)
        if array.ndim == 0:
            array = np.full(len(membranes), float(array))
        if array.shape != (len(membranes),):
            raise InvalidInputError(f"sweep_channels: {key} has shape {array.shape}: one value "
                                    f"a membrane ({len(membranes)}), or one for all")
        per[key] = array
    frames = [sweep(m, **{key: float(a[k]) for key, a in per.items()})
              for k, m in enumerate(membranes)]
    frame = pd.concat(frames, ignore_index=True)
    frame.insert(0, "channel", names)
    return frame
