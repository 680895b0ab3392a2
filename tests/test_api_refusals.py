"""The Python API refuses or warns as scipy does: a non-number is a
TypeError, a size outside any membrane actuator's is refused naming its
unit, a pressure below its load's lift-off warns naming the lift-off
pressure, and every state's warning is a MembraneWarning users can filter."""
import warnings

import numpy as np
import pytest

from cli_helpers import run_cli
from membrane import (InputTypeError, InvalidInputError, Membrane, MembraneError,
                      MembraneWarning, NotLiftedWarning, ThickSheetWarning)

pytestmark = pytest.mark.nojit


@pytest.mark.parametrize("value", ["5e3", None, [5e3], True, b"5"])
def test_a_pressure_that_is_not_a_number_is_a_type_error(value):
    with pytest.raises(TypeError, match=r"pressure = .*: must be a number in Pa") as caught:
        Membrane().solve(pressure=value, force=1.0)
    assert isinstance(caught.value, (InputTypeError, MembraneError))


def test_numpy_numbers_are_numbers():
    a = Membrane().solve(np.float64(5e3), np.array(0.981), warn=False)
    b = Membrane().solve(5e3, 0.981, warn=False)
    assert a.height == b.height


@pytest.mark.parametrize("kwargs, needle", [({"radius": 15.0}, "radius = 15.0 m"),
                                            ({"thickness": 2.0}, "thickness = 2.0 m"),
                                            ({"radius": 1e-7}, "radius = 1e-07 m")])
def test_sizes_no_membrane_actuator_has_are_refused_naming_the_unit(kwargs, needle):
    with pytest.raises(InvalidInputError, match=needle + ": outside the plausible"):
        Membrane(**kwargs)
    with pytest.raises(TypeError, match="radius"):
        Membrane(radius="0.015")


def test_a_pressure_below_lift_off_warns_naming_the_lift_off_pressure():
    m = Membrane()
    lift = m.lift_pressure(0.981)
    with pytest.warns(NotLiftedWarning, match=rf"below the {lift:.6g} Pa that lifts a load of "
                                              r"0.981 N.*kPa"):
        eq = m.solve(pressure=5, force=0.981)
    assert not eq.lifted and eq.warnings and f"{lift:.6g} Pa" in eq.warnings[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing issued with warn=False, nothing at p = 0
        assert m.solve(5, 0.981, warn=False).warnings == eq.warnings
        assert m.solve(0.0, 0.981).warnings == []
        assert m.solve(5e3, 0.0).lifted


def test_every_state_warning_is_issued_and_filterable():
    thick = Membrane(thickness=0.008)
    with pytest.warns(ThickSheetWarning) as seen:
        eq = thick.solve(20e3, 3.0)
    assert [str(w.message) for w in seen] == eq.warnings and eq.warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error", MembraneWarning)
        with pytest.raises(ThickSheetWarning):
            thick.pressure_for(eq.height, 3.0)
        warnings.simplefilter("ignore", MembraneWarning)
        thick.force_for(eq.height, eq.pressure)  # ignored: no error


def test_the_command_line_refuses_abbreviations_and_prints_warnings_once():
    out = run_cli("solve", "--pressure", 5, "--mass-g", 100)
    assert out.returncode == 2 and "--pressure" in out.stderr and "Traceback" not in out.stderr
    out = run_cli("solve", "--pressure-kpa", 0.005, "--force-n", 0.981)
    assert out.returncode == 0 and "Warning" not in out.stderr, out.stderr
    assert out.stdout.count("that lifts a load of 0.981 N") == 1
