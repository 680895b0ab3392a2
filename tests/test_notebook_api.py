"""The model in a notebook: Membrane.sweep over broadcast arrays, compact
reprs, Equilibrium.to_dict, and the docstrings' examples run as doctests."""
import dataclasses
import doctest
import json
import math

import numpy as np
import pandas as pd
import pytest

from conftest import DEFAULT_TABLE
from membrane import (BondedDisc, Gent, InvalidInputError, Membrane, MooneyRivlin, Ogden,
                      SlidingFriction, Yeoh, load_table)

# two answers to the same root, one reached from a neighbour, agree to the
# solver's tolerance (rtol 1e-9 on the shooting residual); 10 rtol leaves
# room for the conditioning of the inverse modes' two nested unknowns
REL = 10 * Membrane().rtol


def test_sweep_broadcasts_to_the_solves_it_stands_for():
    m = Membrane()
    frame = m.sweep(pressure=[4e3, 8e3], force=[[0.5], [1.0], [2.0]])
    assert list(frame.columns) == ["pressure_pa", "force_n", "height_m", "plate_height_m",
                                   "stretch0", "contact_radius_m", "volume_m3", "status"]
    assert len(frame) == 6
    for row, (F, p) in zip(frame.itertuples(), [(F, p) for F in (0.5, 1.0, 2.0)
                                                for p in (4e3, 8e3)]):
        eq = m.solve(p, F)  # load control starts cold, as solve does: the same numbers
        assert (row.pressure_pa, row.force_n) == (p, F)
        assert (row.height_m, row.plate_height_m, row.stretch0, row.contact_radius_m,
                row.volume_m3) == (eq.height, eq.plate_height, eq.stretch0, eq.contact_radius,
                                   eq.volume)
        assert row.status == "ok"


@pytest.mark.parametrize("mode, given, solve", [
    ("pressure_for", dict(height=np.linspace(0.004, 0.018, 8), force=1.0),
     lambda m, h, F: m.pressure_for(h, F).pressure),
    ("force_for", dict(height=0.01, pressure=np.linspace(5e3, 14e3, 8)),
     lambda m, h, p: m.force_for(h, p).force),
])
def test_inverse_sweeps_agree_with_one_solve_a_state(mode, given, solve):
    m = Membrane()
    frame = m.sweep(**given)
    column = "pressure_pa" if mode == "pressure_for" else "force_n"
    h, other = np.broadcast_arrays(*given.values())
    for value, hk, ok in zip(frame[column], h, other):
        assert value == pytest.approx(solve(m, hk, ok), rel=REL)
    assert (frame.status == "ok").all()


def test_a_state_without_an_equilibrium_is_a_row_not_an_exception():
    m = Membrane(material=Gent(mu=20273, jm=17.7))  # locks near stretch 3.2
    frame = m.sweep(height=[0.02, 0.04, 0.03], force=0.5)
    assert list(frame.status) == ["ok", "unreachable", "ok"]
    lost = frame.iloc[1]
    assert lost.height_m == 0.04 and lost.force_n == 0.5
    assert all(math.isnan(lost[c]) for c in ("pressure_pa", "stretch0", "volume_m3"))
    flat = Membrane().sweep(pressure=100.0, force=[5.0, 8.0])  # below p_min = F / (pi r0^2)
    assert list(flat.status) == ["not_lifted", "not_lifted"] and (flat.height_m == 0).all()


@pytest.mark.nojit
@pytest.mark.parametrize("kwargs, needle", [
    (dict(pressure=[4e3, -1.0], force=1.0), "pressure[1] = -1.0"),
    (dict(pressure=4e3, force=[[1.0, float("nan")]]), "force[0, 1] = nan"),
    (dict(pressure=["a"], force=1.0), "not numbers"),
    (dict(pressure=4e3), "two of pressure, force and height"),
    (dict(pressure=4e3, force=1.0, height=0.01), "two of pressure, force and height"),
    (dict(pressure=[1e3, 2e3], force=[1.0, 2.0, 3.0]), "do not broadcast"),
])
def test_bad_sweeps_are_refused_naming_the_value(kwargs, needle):
    with pytest.raises(InvalidInputError) as info:
        Membrane().sweep(**kwargs)
    assert needle in str(info.value)


def test_reprs_are_short_and_rounded():
    m = Membrane()
    yeoh = Membrane(material=Yeoh(13871.83, -1132.581, 125.8357))
    states = [m.solve(5e3, 0.981), m.solve(100.0, 5.0), m.force_for(0.02, 3e3),
              m.pressure_for(0.01, 1.0), yeoh.solve(8e3, 2.0)]
    for eq in states:
        text = repr(eq)
        assert len(text) <= 200 and "\n" not in text, text
        assert not any(len(digits) > 6 for digits in
                       __import__("re").findall(r"\d+\.(\d+)", text)), text
    assert "h0=5.01195 mm" in repr(states[0])
    table = load_table(DEFAULT_TABLE)
    assert len(repr(table)) <= 200 and "201 heights" in repr(table)
    assert "<table>" in table._repr_html_()
    from controller import ForceController
    fc = repr(ForceController(table))
    assert fc.startswith("ForceController(") and len(fc) <= 200 and "0-20 mm" in fc
    for obj in (MooneyRivlin(), Gent(14332, 50), Ogden(mu=(1e4,), alpha=(2.0,)),
                SlidingFriction(0.3, "outward"), BondedDisc(0.005), m):
        assert len(repr(obj)) <= 200


def test_to_dict_is_public_and_json():
    eq = Membrane().solve(5e3, 0.981)
    d = eq.to_dict()
    public = {f.name for f in dataclasses.fields(eq) if not f.name.startswith("_")} - {"membrane"}
    assert set(d) == public | {"warnings"}
    assert json.loads(json.dumps(d)) == d
    assert d["height"] == eq.height and d["lifted"] is True and isinstance(d["iterations"], int)


def test_the_docstrings_examples_run():
    import controller.control.interpolant
    import controller.control.setpoints
    import controller.replay.scene
    import membrane.materials.mooney_rivlin
    import membrane.model
    import membrane.tables
    attempted = 0
    for module in (membrane.model, membrane.tables, membrane.materials.mooney_rivlin,
                   controller.control.interpolant, controller.control.setpoints,
                   controller.replay.scene):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0, module.__name__
        attempted += result.attempted
    assert attempted >= 20


def _public_callables():
    """(name, object, parameter names) for every class and function the two
    packages export, and every public method and property of the classes
    (exceptions aside: their message is their documentation)."""
    import inspect

    import controller
    import membrane
    for package in (membrane, controller):
        for name in package.__all__:
            obj = getattr(package, name)
            if inspect.isfunction(obj):
                yield name, obj, obj
            elif inspect.isclass(obj) and not issubclass(obj, BaseException):
                yield name, obj, obj.__init__ if "__init__" in vars(obj) else None
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, (staticmethod, classmethod)):
                        member = member.__func__
                    if isinstance(member, property) or inspect.isfunction(member):
                        signed = member.fget if isinstance(member, property) else member
                        yield f"{name}.{attr}", getattr(obj, attr), signed


def test_every_public_name_is_documented_with_its_parameters():
    """The API reference is made from the docstrings: each public class,
    function, method and property has one (its own or the base class's that
    it implements), and it names every parameter the call takes."""
    import inspect
    missing = []
    for name, obj, signed in _public_callables():
        doc = inspect.getdoc(obj) or ""
        if not doc.strip():
            missing.append(f"{name}: no docstring")
            continue
        params = [] if signed is None or not callable(signed) else [
            p for p in inspect.signature(signed).parameters
            if p not in ("self", "cls") and not p.startswith("_")]
        unnamed = [p for p in params if p not in doc]
        if unnamed:
            missing.append(f"{name}: does not name {', '.join(unnamed)}")
    assert not missing, "\n".join(missing)


def test_a_sweep_is_a_frame_with_categorical_status():
    frame = Membrane().sweep(height=0.01, force=[0.5, 1.0])
    assert isinstance(frame, pd.DataFrame)
    from membrane.tables import STATUS_NAMES
    assert list(frame.status.cat.categories) == ["ok", "not_lifted", "unreachable", "failed"]
    assert list(frame.status.cat.categories) == list(STATUS_NAMES)  # one set of names


def test_a_state_draws_itself_and_solve_writes_the_figure(tmp_path):
    """Equilibrium.plot draws the sheet in section across both halves, the
    plate at its height and the clamp, to scale; solve --plot writes it."""
    import matplotlib
    matplotlib.use("Agg")
    from cli_helpers import run_cli
    eq = Membrane().solve(5e3, 0.981)
    ax = eq.plot()
    assert ax.get_aspect() == 1.0  # to scale
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["sheet", "clamp", "plate"]
    plate = [p for p in ax.patches if p.get_label() == "plate"][0]
    top = eq.membrane.thickness / 2 * 1e3  # the undeformed top surface
    assert plate.get_y() == pytest.approx(top + eq.plate_height * 1e3)
    assert plate.get_width() > 2 * eq.contact_radius_deformed * 1e3
    sheet = [p for p in ax.patches if p.get_label() == "sheet"][0].get_xy()  # the right half
    # reaches the clamp, its outer surface within half a thickness (1 mm) of r0
    assert sheet[:, 0].max() == pytest.approx(15.0, abs=top + 0.01)
    assert sheet[:, 1].max() == pytest.approx(eq.height * 1e3 + top, rel=0.05)
    out = tmp_path / "state.png"
    proc = run_cli("solve", "--pressure-kpa", 5, "--mass-g", 100, "--plot", out)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10000
    bad = run_cli("solve", "--pressure-kpa", 5, "--mass-g", 100, "--plot", tmp_path / "x.pdf")
    assert bad.returncode == 2 and "--plot" in bad.stderr
