"""A rig's sensors as a device profile gives them: which of the module's
input registers holds each, and how its counts become metres or newtons.

The same RS-485 analogue module that drives the K8P usually has inputs to
spare: a height sensor (laser triangulation or an LVDT, 0-10 V) and a load
cell behind its amplifier (0-10 V) go there. A profile names them in
``[inputs.height]`` and ``[inputs.force]`` (docs/control.md):

    function   3 (holding) or 4 (input registers)
    register   0 to 65535, not one the output or the monitor input uses
    scale      the unit (m or N) per count, finite and not 0
    offset     the unit at 0 counts (default 0)
    min, max   the sensor's range in its unit: a reading outside it is a
               sensor fault, not a measurement
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InvalidSetting

REGISTER_MAX = 65535  # a Modbus register holds 16 bits

SENSORS = {"height": "m", "force": "N"}
_KEYS = {"function": int, "register": int, "scale": float, "offset": float, "min": float,
         "max": float}


@dataclass(frozen=True)
class SensorInput:
    """One sensor on one of the module's input registers.

    Attributes
    ----------
    name : str
        "height" or "force".
    unit : str
        "m" or "N".
    function, register : int
        The Modbus function (3 or 4) and register that hold its counts.
    scale, offset : float
        value = offset + scale * counts, in the unit.
    low, high : float
        The sensor's range, in the unit.
    """

    name: str
    unit: str
    function: int
    register: int
    scale: float
    offset: float
    low: float
    high: float

    def value(self, counts: int) -> float:
        """The reading, in the unit, of ``counts`` on the register."""
        return self.offset + self.scale * counts

    def counts(self, value: float) -> int:
        """The counts a reading of ``value`` (in the unit) shows, clipped to a
        register's range (what a simulated module serves)."""
        return int(min(max(round((value - self.offset) / self.scale), 0), REGISTER_MAX))

    def in_range(self, value: float) -> bool:
        """Whether ``value`` (in the unit) lies inside the sensor's range."""
        return math.isfinite(value) and self.low <= value <= self.high


def parse_sensors(raw, source, taken):
    """The ``[inputs.*]`` tables of a profile, checked: a tuple of
    SensorInput; InvalidSetting naming the key. taken: the (function,
    register) pairs the output and the monitor input already use."""
    if not isinstance(raw, dict):
        raise InvalidSetting(f"{source}: [inputs] must hold tables [inputs.height], "
                             "[inputs.force]")
    unknown = sorted(set(raw) - set(SENSORS))
    if unknown:
        raise InvalidSetting(f"{source}: inputs.{unknown[0]}: unknown sensor; known: "
                             f"{', '.join(SENSORS)}")
    out, used = [], dict(taken)
    for name, unit in SENSORS.items():
        if name in raw:
            sensor = _sensor(name, unit, raw[name], f"{source}: inputs.{name}")
            key = (sensor.function, sensor.register)
            if key in used:
                raise InvalidSetting(f"{source}: inputs.{name}.register = {sensor.register}: "
                                     f"already the {used[key]}'s (function {sensor.function})")
            used[key] = f"{name} sensor"
            out.append(sensor)
    return tuple(out)


def _sensor(name, unit, given, where):
    if not isinstance(given, dict):
        raise InvalidSetting(f"{where} must be a table")
    extra = sorted(set(given) - set(_KEYS))
    if extra:
        raise InvalidSetting(f"{where}.{extra[0]}: unknown key; known: {', '.join(_KEYS)}")
    for key in ("register", "scale", "min", "max"):
        if key not in given:
            raise InvalidSetting(f"{where}.{key} is required")
    values = {}
    for key, kind in _KEYS.items():
        value = given.get(key, {"function": 4, "offset": 0.0}.get(key))
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
            (kind is float or isinstance(value, int))
        if not ok or (kind is float and not math.isfinite(value)):
            raise InvalidSetting(f"{where}.{key} = {value!r}: must be a finite "
                                 f"{'integer' if kind is int else 'number'}")
        values[key] = kind(value)
    if values["function"] not in (3, 4):
        raise InvalidSetting(f"{where}.function = {values['function']}: 3 (holding) or 4 "
                             "(input registers)")
    if not 0 <= values["register"] <= REGISTER_MAX:
        raise InvalidSetting(f"{where}.register = {values['register']}: 0 to {REGISTER_MAX}")
    if values["scale"] == 0.0:
        raise InvalidSetting(f"{where}.scale = 0: the {unit} per count must not be 0")
    if not values["min"] < values["max"]:
        raise InvalidSetting(f"{where}: min = {values['min']!r} {unit} is not below max = "
                             f"{values['max']!r} {unit}")
    lo, hi = sorted((values["offset"], values["offset"] + values["scale"] * REGISTER_MAX))
    if values["min"] < lo or values["max"] > hi:
        raise InvalidSetting(f"{where}: the range {values['min']:g} to {values['max']:g} {unit} "
                             f"lies outside what the register can show ({lo:g} to {hi:g} "
                             f"{unit} at this scale and offset)")
    return SensorInput(name, unit, values["function"], values["register"], values["scale"],
                       values["offset"], values["min"], values["max"])
