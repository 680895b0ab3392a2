"""The model against the paper's measurements (issue 36, item 3), computed
here from the model at test time, with bounds stated and justified below.
The paper's measured numbers are written here from its text ("Modelling the
inflation of an elastic membrane with a load", Experiments 1 and 3); the
report's constants (membrane_actuator/studies/paper_figures.py) are not evidence.

Experiment 1, the pressure that lifts the load (measured thresholds, 2 mm
Ecoflex 00-50 sheets): the model's p_min = F / (pi r0^2) rests on the
clamped radius r0, and a 2 mm sheet clamped at a printed edge has an
effective free radius uncertain by about half its thickness (assumed: it
bends over the clamp's lip). The bound is the model's own p_min at r0 +- h/2:
at r0 = 10 mm that is -17 % to +23 %, at 15 mm -12 % to +15 %. A p_min
formula off by a factor (the load's mass, g, the contact area) leaves it.

Experiment 3, the stack's height at 15 kPa (measured 51.23 mm, the plates'
travel: the model's plate heights, docs/physics.md): the stack slides on
three rods, whose friction the model leaves out and which can only hold the
plates down, so the measurement may not lie above the model; and the model
may not lie more than 10 % above it (the paper calls its own model's
agreement "in trend" and says the two deviate above 10 kPa: 10 % is the
agreement this package claims, docs/validation.md). A 25 % error in the
sheets' modulus puts the model's height at 36 mm (stiffer) or 100 mm
(softer): outside on either side.

The stack's top threshold (3.23 kPa measured, 2.78 kPa modelled, +16 %) is
outside the radius band and is not asserted: docs/validation.md lists it.
"""
import pytest

from membrane import PAPER_GRAVITY, Membrane
from membrane.applications.stack import Stack

HALF_THICKNESS_MM = 1.0  # the effective clamped radius's uncertainty: half the 2 mm sheet
# (r0 mm, load g): the threshold the paper measured, kPa
EXPERIMENT_1 = {(10, 100): 2.98, (15, 100): 1.41, (10, 200): 5.34, (15, 200): 2.56}
STACK_MASSES_KG = (0.200, 0.220, 0.240)  # the top load, and each actuator's 20 g below it
STACK_HEIGHT_MM = 51.23
STACK_AGREEMENT = 0.10


@pytest.mark.parametrize("case", sorted(EXPERIMENT_1))
def test_experiment_1_thresholds_within_the_clamped_radius_band(case):
    r0_mm, mass_g = case
    force = mass_g * 1e-3 * PAPER_GRAVITY
    low = Membrane(radius=(r0_mm + HALF_THICKNESS_MM) * 1e-3).p_min(force)
    high = Membrane(radius=(r0_mm - HALF_THICKNESS_MM) * 1e-3).p_min(force)
    measured = EXPERIMENT_1[case] * 1e3
    assert low <= measured <= high, (case, low, measured, high)


def test_experiment_3_stack_height_at_15_kpa():
    state = Stack.from_masses(STACK_MASSES_KG, gravity=PAPER_GRAVITY).solve(15e3)
    model = state.total_plate_height * 1e3
    assert STACK_HEIGHT_MM <= model <= STACK_HEIGHT_MM * (1 + STACK_AGREEMENT), model
