"""Effects a scene can switch on.

An effect that is not named is not built: no object, no random generator, no draws, no cost.

Each effect has its own random generator, seeded from the scene's seed and
the effect's name, so switching one effect on never changes another's draws.
Parameters are SI; defaults are assumptions stated beside each.

Every effect declares the stage of the loop it acts at (``stage``, one of
STAGES) and lives in the one registry EFFECTS; the replay asks the registry
what acts where. Adding an effect is a class here with its stage: a
regulator property (``profile_field``: the profile value its parameter
replaces), a setpoint-chain stage (``chain_stage``), or a random draw
(``__init__(params, rng)`` and ``__call__``) at a sensor, the supply or the
link.
"""
import math
import zlib
from typing import ClassVar

import numpy as np


def effect_seed(seed, name: str):
    """Give one effect's seed: the scene's ``seed`` and the effect's ``name`` together."""
    return [int(seed), zlib.crc32(name.encode())]


def effect_rng(seed, name: str):
    """Give the random generator of one effect (only ever made for named effects).

    Parameters
    ----------
    seed : int
        The scene's seed.
    name : str
        The effect's key in EFFECTS.
    """
    return np.random.default_rng(effect_seed(seed, name))


STAGES = (
    "regulator",  # the regulator's own behaviour (its profile)
    "command",  # the setpoint chain, before the regulator
    "link",  # when a command takes effect
    "supply",  # the regulated output pressure
    "height_sensor",  # the plate height the controller sees
    "force_sensor",  # the force the sensor reads
    "plant",  # how the membrane responds (the force it exerts)
    "pneumatics",  # the air's mass balance: how fast the output follows (in place of lag)
    "manifold",  # an array's channels drawing their air through one supply path
)


# The largest value an effect's parameter may take, by its unit: past these
# it describes no rig and only makes the replay fail later, naming a derived
# pressure instead of the parameter (assumed bounds, generous on purpose):
# the regulator's whole range for a pressure; a minute for a time (a trial's
# order); the table's 20 mm for a length; 20 N (the table's largest force)
# for a force noise; 10 for a friction coefficient (silicone on dry glass
# is 1-3); 1 kHz for a ripple (the fastest control rate).
UNIT_MAX = {"Pa": 100e3, "s": 60.0, "m": 0.02, "N": 20.0, "-": 10.0, "Hz": 1e3,
            # the pneumatics': a 10 bar supply, a 1000 ml chamber, a 10 dm^3/(s bar) valve
            # (an industrial regulator's), a band of the whole 0-1 bar range, 400 K
            "kPa": 1e3, "ml": 1e3, "dm3/(s bar)": 10.0, "K": 400.0}


class Effect:
    """Base of the effects: parameters with their defaults, units and notes, and the stage."""

    params: ClassVar[dict[str, tuple]] = {}  # name -> (default, unit, note)
    positive: ClassVar[tuple[str, ...]] = ()  # parameters that must be > 0 (not only >= 0)
    stage: ClassVar[str | None] = None
    profile_field: ClassVar[tuple[str, str] | None] = None  # regulator: (profile field, parameter)
    replaces: ClassVar[tuple[str, ...]] = ()  # effects it takes the place of (not named with it)
    in_process_only: ClassVar[str | None] = None  # why it cannot act behind a pty's regulator
    array_only: ClassVar[str | None] = None  # why a single membrane's scene cannot have it

    @classmethod
    def check(cls, name: str, given, error):
        """Give an effect's parameters, defaults filled in.

        ``name``'s parameters from ``given``; a bad one raises ``error`` naming it.
        """
        extra = set(given) - set(cls.params)
        if extra:
            raise error(f"effects.{name}.{sorted(extra)[0]}: unknown parameter; known: "
                        f"{', '.join(sorted(cls.params)) or 'none'}")
        out = {}
        for key, (default, unit, _) in cls.params.items():
            value = given.get(key, default)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise error(f"effects.{name}.{key} = {value!r}: must be a number ({unit})")
            value = float(value)
            if not math.isfinite(value) or value < 0:
                raise error(f"effects.{name}.{key} = {value!r} {unit}: must be finite and >= 0")
            top = UNIT_MAX.get(unit, math.inf)
            if value > top:
                shown = "" if unit == "-" else f" {unit}"
                raise error(f"effects.{name}.{key} = {value!r}{shown}: at most {top:g}{shown} "
                            "(larger describes no rig)")
            if key in cls.positive and value == 0:
                raise error(f"effects.{name}.{key} = {value!r} {unit}: must be > 0 (leave the "
                            "effect out for none)")
            out[key] = value
        return out


class Lag(Effect):
    """Regulator response lag, first order."""

    stage = "regulator"
    profile_field = ("response_time_s", "time_constant_s")
    params = {"time_constant_s": (0.030, "s", "assumed, as the K8P profile")}
    positive = ("time_constant_s",)


class DeadBand(Effect):
    """Regulator dead band: no correction while |command - output| is below it."""

    stage = "regulator"
    profile_field = ("dead_band_pa", "width_pa")
    params = {"width_pa": (100.0, "Pa", "assumed, as the K8P profile")}


class Hysteresis(Effect):
    """Regulator hysteresis: the command acts through a play of this width."""

    stage = "regulator"
    profile_field = ("hysteresis_pa", "width_pa")
    params = {"width_pa": (200.0, "Pa", "assumed, as the K8P profile")}


class Repeatability(Effect):
    """Regulator repeatability.

    Each new command settles with an offset drawn from N(0, sd_pa) (the regulator model's own
    generator).
    """

    stage = "regulator"
    profile_field = ("repeatability_pa", "sd_pa")
    params = {"sd_pa": (50.0, "Pa", "assumed, as the K8P profile")}


class Resolution(Effect):
    """Regulator command resolution (quantisation)."""

    params = {"step_pa": (100e3 / 4096, "Pa", "assumed, 12 bits of 100 kPa")}
    positive = ("step_pa",)
    stage = "command"

    @staticmethod
    def chain_stage(params, ceiling_pa: float):
        """Give the setpoint-chain stage of ``params`` below ``ceiling_pa``."""
        from ..control.setpoints import Quantiser
        return Quantiser(params["step_pa"], ceiling=ceiling_pa)


class NormalDraws:
    """Draws of N(loc, scale) from one generator, one a call, taken from it in blocks.

    The same numbers in the same order as one ``rng.normal(loc, scale)`` a call: numpy's
    Generator fills an array draw by draw with the same ziggurat (tests/test_replay.py
    checks it), and a noise's generator is its own (effect_rng), so drawing ahead changes
    nothing another draw sees. A call into the Generator costs more than the tick's
    arithmetic around it; a block of BLOCK costs about as much as a handful of calls.
    """

    BLOCK = 256

    def __init__(self, rng, loc: float, scale: float) -> None:
        self.rng, self.loc, self.scale = rng, loc, scale
        self._block: list[float] = []
        self._next = 0

    def __call__(self) -> float:
        """Give the next draw."""
        k = self._next
        if k == len(self._block):
            self._block = self.rng.normal(self.loc, self.scale, self.BLOCK).tolist()
            k = 0
        self._next = k + 1
        return self._block[k]


class SupplyNoise(Effect):
    """Supply pressure ripple (sinusoid) and noise on the regulated output."""

    stage = "supply"
    params = {"sigma_pa": (20.0, "Pa", "assumed"), "ripple_pa": (0.0, "Pa", "assumed"),
              "ripple_hz": (2.0, "Hz", "assumed, compressor cycling")}
    positive = ("ripple_hz",)

    def __init__(self, p, rng) -> None:
        self.p, self.rng = p, rng
        self._draw = NormalDraws(rng, 0.0, p["sigma_pa"])
        self._ripple_pa, self._omega = p["ripple_pa"], 2 * math.pi * p["ripple_hz"]

    def __call__(self, t: float):
        """Give the supply's deviation (Pa) at time ``t``."""
        return self._ripple_pa * math.sin(self._omega * t) + self._draw()


class SerialLatency(Effect):
    """Delay between sending a command and the regulator applying it."""

    stage = "link"
    in_process_only = ("over a pseudo-terminal the latency is the real link's; it cannot be "
                       "simulated there")
    params = {"mean_s": (0.002, "s", "assumed"), "jitter_s": (0.001, "s", "assumed")}

    def __init__(self, p, rng) -> None:
        self.p, self.rng = p, rng
        self._draw = NormalDraws(rng, p["mean_s"], p["jitter_s"])

    def __call__(self):
        """Draw the next command's latency, in s."""
        return max(0.0, self._draw())


class PositionNoise(Effect):
    """Noise of the plate height the controller sees (NDI Aurora-like)."""

    stage = "height_sensor"
    params = {"sigma_m": (0.1e-3, "m", "assumed: of the order of an Aurora's 0.5 mm RMS, "
                                         "filtered")}

    def __init__(self, p, rng) -> None:
        self.p, self.rng = p, rng
        self._draw = NormalDraws(rng, 0.0, p["sigma_m"])

    def __call__(self):
        """Draw the next height reading's error, in m."""
        return self._draw()


class ForceNoise(Effect):
    """Noise of the force sensor (IIT FT17-like)."""

    stage = "force_sensor"
    params = {"sigma_n": (0.02, "N", "assumed")}

    def __init__(self, p, rng) -> None:
        self.p, self.rng = p, rng
        self._draw = NormalDraws(rng, 0.0, p["sigma_n"])

    def __call__(self):
        """Draw the next force reading's error, in N."""
        return self._draw()


class PlateFriction(Effect):
    """Coulomb friction between the sheet and the plate.

    The plant's force comes from the full-slip branch of the present sense
    of sliding of the contact disc: outward while the plate rises (the disc
    is stretched further as the pressure climbs under a nearly constant
    load), inward while it falls. At a reversal the disc first sticks and
    then slides the other way: the force passes from the old branch to the
    new one linearly over stick_m of plate travel (the passage rule, assumed:
    partial sticking is not modelled). Where a branch has no full-slip state
    (outward friction holding a wide contact disc: it sticks), the force of
    the frictionless plate stands in for it (assumed: the sticking disc's
    force lies between the branches).
    """

    stage = "plant"
    params = {
        "mu": (0.15, "-", "assumed: silicone on a smooth plate with a lubricant film; dry "
                          "silicone on acrylic or aluminium gives 0.5 and more, soap or oil "
                          "films 0.05 to 0.3"),
        "stick_m": (0.3e-3, "m", "assumed: a sheet-thickness fraction of plate travel for the "
                                 "disc to shear from one sense of slip to the other"),
    }
    positive = ("stick_m",)

    @staticmethod
    def plant(params, membrane):
        """Give the plant with friction for ``params`` on ``membrane``."""
        from .friction import FrictionPlant
        return FrictionPlant(membrane, params["mu"], params["stick_m"])


class PneumaticsEffect(Effect):
    """The output's response from the air's mass balance, in place of the lag.

    The output's response from the air's mass balance (controller/plant/pneumatics.py) in place
    of the assumed first-order lag: the valve's ISO 6358 flow paths and pressure loop, the
    tubing's dead volume and the membrane's own volume at the plate's height. Defaults: the
    shipped devices/pneumatics_k8p.toml's (every one assumed).
    """

    stage = "pneumatics"
    replaces = ("lag",)
    in_process_only = "simulated in-process only"
    params = {"supply_kpa": (200.0, "kPa", "assumed"),
              "supply_conductance_dm3_s_bar": (0.05, "dm3/(s bar)", "assumed"),
              "supply_critical_ratio": (0.3, "-", "assumed"),
              "exhaust_conductance_dm3_s_bar": (0.05, "dm3/(s bar)", "assumed"),
              "exhaust_critical_ratio": (0.3, "-", "assumed"),
              "proportional_band_kpa": (2.0, "kPa", "assumed"),
              "dead_volume_ml": (5.0, "ml", "assumed"),
              "temperature_k": (293.15, "K", "assumed"),
              "polytropic_index": (1.0, "-", "isothermal")}
    positive = ("supply_kpa", "supply_conductance_dm3_s_bar", "exhaust_conductance_dm3_s_bar",
                "proportional_band_kpa", "temperature_k")

    @classmethod
    def check(cls, name: str, given, error):
        """Give an effect's parameters, checked as a plant.

        ``name``'s parameters from ``given``; a bad one raises ``error`` naming it.
        """
        out = super().check(name, given, error)
        from .pneumatics import PneumaticParameters
        try:
            PneumaticParameters(**out).check()
        except ValueError as exc:
            raise error(f"effects.{name}: {exc}") from None
        return out


class SharedSupplyEffect(Effect):
    """An array's channels fill through one supply path (controller/plant/shared_supply.py).

    The source feeds a manifold through one ISO 6358 flow path, and every channel's valve
    draws from the manifold: channels filling at once slow each other. Every figure assumed:
    the path about twice one K8P's valve (a 4 mm line, a filter and the manifold's inlet from
    a shared filter-regulator), so that two channels filling at full opening already draw
    what it passes; the manifold a 10 ml block. An array's (``step --array``); a single
    membrane's scene refuses it.
    """

    stage = "manifold"
    array_only = "an array's channels share it (step --array); a scene drives one membrane"
    params = {"conductance_dm3_s_bar": (0.1, "dm3/(s bar)", "assumed"),
              "critical_ratio": (0.3, "-", "assumed: as the valves' paths"),
              "manifold_volume_ml": (10.0, "ml", "assumed")}
    positive = ("conductance_dm3_s_bar", "manifold_volume_ml")

    @classmethod
    def check(cls, name: str, given, error):
        """Give the parameters, the critical ratio below 1 (ISO 6358's b)."""
        out = super().check(name, given, error)
        if not out["critical_ratio"] < 1.0:
            raise error(f"effects.{name}.critical_ratio = {out['critical_ratio']!r}: must be "
                        "below 1 (ISO 6358's b)")
        return out

    @staticmethod
    def plant(parameters, volumes, params, substeps_per_tau=None):
        """Return the shared supply of the channels' ``parameters`` and ``volumes``."""
        from .shared_supply import SharedSupply
        return SharedSupply(parameters, volumes, params["conductance_dm3_s_bar"],
                            params["critical_ratio"], params["manifold_volume_ml"],
                            substeps_per_tau)


EFFECTS: dict[str, type[Effect]] = {
    "pneumatics": PneumaticsEffect,
    "lag": Lag, "dead_band": DeadBand, "hysteresis": Hysteresis,
    "repeatability": Repeatability, "resolution": Resolution,
    "supply_noise": SupplyNoise, "serial_latency": SerialLatency,
    "position_noise": PositionNoise, "force_noise": ForceNoise, "plate_friction": PlateFriction,
    "shared_supply": SharedSupplyEffect,
}
RANDOM_EFFECTS = tuple(name for name, cls in EFFECTS.items() if "__init__" in cls.__dict__)
# the regulator's own effects, in the registry's order: what its model simulates
REGULATOR_EFFECTS = tuple(name for name, cls in EFFECTS.items() if cls.stage == "regulator")


def regulator_figures(profile, names):
    """Give the profile figures a regulator's named effects act with.

    Parameters
    ----------
    profile : RegulatorProfile
        The regulator's figures.
    names : iterable of str
        Effects of stage "regulator" (REGULATOR_EFFECTS); the others' figures
        are 0 (off).

    Returns
    -------
    dict
        ``{profile field: value}`` for every regulator effect, e.g.
        ``{"response_time_s": 0.03, "dead_band_pa": 0.0, ...}``.

    Raises
    ------
    ValueError
        A name that is not a regulator effect, naming the known ones.
    """
    names = set(names)
    unknown = names - set(REGULATOR_EFFECTS)
    if unknown:
        raise ValueError(f"unknown regulator effects {sorted(unknown)}; known: "
                         f"{REGULATOR_EFFECTS}")
    return {EFFECTS[n].profile_field[0]: getattr(profile, EFFECTS[n].profile_field[0])
            if n in names else 0.0 for n in REGULATOR_EFFECTS}
