"""Regulator profiles as data, with the source of every number.

The simulated regulator is modelled on the Camozzi K8P proportional micro
pressure regulator named in the source paper (Experiment 2). The paper gives
no figures for it and no K8P datasheet was at hand, so every number below is
marked as assumed: typical of proportional micro regulators, to be replaced
by the datasheet's values. A real K8P takes an analogue command (0-10 V or
4-20 mA); this package drives it through a serial-to-analogue bridge that
speaks the wire format in controller/link/ascii_codec.py (docs/control.md).
"""
import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class RegulatorProfile:
    """A regulator's datasheet figures, each marked with its source.

    Attributes
    ----------
    name : str
        The regulator's name.
    full_scale_pa : float
        Pa, the output range's top (from 0).
    resolution_pa : float
        Pa, the smallest command step.
    response_time_s : float
        s, the output's first-order time constant.
    dead_band_pa : float
        Pa, no correction while the command and the output differ by less.
    hysteresis_pa : float
        Pa, the width of the command's play.
    repeatability_pa : float
        Pa, the settled output's standard deviation, per new command.
    watchdog_s : float
        s, no valid command for this long and the regulator vents.
    sources : dict
        Where each figure comes from (a datasheet, or "assumed" and why).
    """

    name: str
    full_scale_pa: float  # output range 0 .. full scale
    resolution_pa: float  # smallest command step
    response_time_s: float  # first-order time constant of the output
    dead_band_pa: float  # no correction while |command - output| is below this
    hysteresis_pa: float  # width of the command play (backlash)
    repeatability_pa: float  # standard deviation of the settled output, per new command
    watchdog_s: float  # no valid command for this long: vent to 0
    sources: dict = field(default_factory=dict, compare=False)

    # A first-order output is within 1 % of a step after ln(100) = 4.6 time
    # constants; 5 is the settling time a readback is given (assumed: the
    # datasheet's settling time, where one is given, takes its place).
    SETTLING_TIME_CONSTANTS = 5.0

    @property
    def settling_time_s(self) -> float:
        """s, how long the output may take to follow a command."""
        return self.SETTLING_TIME_CONSTANTS * self.response_time_s

    @property
    def readback_tolerance_pa(self) -> float:
        """Pa, how far a settled output may lie from its command.

        The dead band, half the hysteresis, four standard deviations of repeatability and
        one step of resolution.
        """
        return (self.dead_band_pa + 0.5 * self.hysteresis_pa + 4.0 * self.repeatability_pa
                + self.resolution_pa)

    @property
    def vent_time_s(self) -> float:
        """s, how long a vent may take to read as vented.

        The first-order fall from full scale to ``vented_pa``, and half as long again.
        """
        return 1.5 * self.response_time_s * math.log(max(self.full_scale_pa / self.vented_pa,
                                                         math.e))

    @property
    def vented_pa(self) -> float:
        """Pa, the output below which the regulator reads as vented.

        Its dead band, or one step of resolution if that is coarser (a vented regulator
        exhausts to 0; its reading is 0 to within its own control band).
        """
        return max(self.dead_band_pa, self.resolution_pa)


K8P = RegulatorProfile(
    name="Camozzi K8P (simulated)",
    full_scale_pa=100e3,
    resolution_pa=100e3 / 4096,
    response_time_s=0.030,
    dead_band_pa=100.0,
    hysteresis_pa=200.0,
    repeatability_pa=50.0,
    watchdog_s=0.5,
    sources={
        "full_scale_pa": "assumed: a 0-1 bar model (the experiments stay below 20 kPa)",
        "resolution_pa": "assumed: a 12-bit command through the serial-to-analogue bridge",
        "response_time_s": "assumed: typical of proportional micro regulators",
        "dead_band_pa": "assumed: 0.1 % of full scale",
        "hysteresis_pa": "assumed: 0.2 % of full scale",
        "repeatability_pa": "assumed: 0.05 % of full scale (one standard deviation)",
        "watchdog_s": "this package's choice for the simulator and the bridge",
    },
)
