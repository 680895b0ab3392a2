"""A rig's sensors as a device profile gives them.

Which of the module's input registers holds each, and how its counts become metres or newtons.

The same RS-485 analogue module that drives the K8P usually has inputs to
spare: a height sensor (laser triangulation or an LVDT, 0-10 V) and a load
cell behind its amplifier (0-10 V) go there. A profile names them in
``[inputs.height]`` and ``[inputs.force]`` (docs/control.md):

    function   3 (holding) or 4 (input registers)
    register   0 to 65535, not one the output or the monitor input uses
    type       how the register holds the reading: "uint16" (default), "int16"
               (a bipolar input: -2 counts of noise is -2, not 65534), or in
               two registers read in one request "uint32", "int32", "float32"
    word_order for the 32-bit types: "big" (default: the high word in the
               first register) or "little"
    scale      the unit (m or N) per count (per unit of a float32), finite and
               not 0
    offset     the unit at 0 counts (default 0)
    min, max   the sensor's range in its unit: a reading outside it (by more
               than the band below) is a sensor fault, not a measurement
    band_counts  the noise allowed beyond min and max, in counts (default
               RANGE_BAND_COUNTS): a tared load cell at rest reads a few counts
               either side of 0 N, inside the range's min = 0
    tared_counts the counts the last tare read (calibrate --tare writes it),
               for messages
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from ..errors import InvalidSetting

REGISTER_MAX = 65535  # a Modbus register holds 16 bits

SENSORS = {"height": "m", "force": "N"}
_KEYS = {"function": int, "register": int, "type": str, "word_order": str, "scale": float,
         "offset": float, "min": float, "max": float, "band_counts": float,
         "tared_counts": float}
# Assumed: an analogue input's noise, peak, is a few counts (4 to 7 measured
# on the rig); 20 counts either side of the range take a tared load
# cell at rest (0 N, its noise on both sides) without a fault, and are 0.2 %
# of a 10000-count range.
RANGE_BAND_COUNTS = 20.0
FLOAT32_MAX = 3.4028234663852886e38
# each register type's raw range and width in registers
TYPES = {"uint16": (0, REGISTER_MAX, 1), "int16": (-32768, 32767, 1),
         "uint32": (0, 2 ** 32 - 1, 2), "int32": (-2 ** 31, 2 ** 31 - 1, 2),
         "float32": (-FLOAT32_MAX, FLOAT32_MAX, 2)}
WORD_ORDERS = ("big", "little")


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
    kind: str = "uint16"
    word_order: str = "big"
    band_counts: float = RANGE_BAND_COUNTS
    tared_counts: float | None = None

    @property
    def width(self) -> int:
        """Registers the reading takes (1, or 2 for a 32-bit type)."""
        return TYPES[self.kind][2]

    @property
    def raw_range(self) -> tuple:
        """(lowest, highest) raw number the register type can hold."""
        return TYPES[self.kind][:2]

    def decode(self, registers) -> float:
        """Return the raw number the ``registers`` hold.

        Return the raw number (counts, or a float32's value) the ``registers`` (16-bit
        each, in the order read) hold.
        """
        if self.width == 1:
            word = registers[0]
            return word - 0x10000 if self.kind == "int16" and word >= 0x8000 else word
        high, low = registers if self.word_order == "big" else registers[::-1]
        data = struct.pack(">HH", high, low)
        return struct.unpack({"uint32": ">I", "int32": ">i", "float32": ">f"}[self.kind],
                             data)[0]

    def encode(self, raw) -> tuple:
        """Return the registers that hold the raw number ``raw`` (what a simulated module serves)."""
        if self.width == 1:
            return (int(raw) & 0xFFFF,)
        code = {"uint32": ">I", "int32": ">i", "float32": ">f"}[self.kind]
        high, low = struct.unpack(">HH", struct.pack(code, raw))
        return (high, low) if self.word_order == "big" else (low, high)

    def value(self, counts: float) -> float:
        """Return the reading, in the unit, of the raw number ``counts`` (decoded)."""
        return self.offset + self.scale * counts

    def counts(self, value: float):
        """Return the raw number a reading of ``value`` (in the unit) shows.

        Clipped to the type's range (what a simulated module serves).
        """
        lo, hi = self.raw_range
        raw = (value - self.offset) / self.scale
        if self.kind == "float32":
            return float(min(max(raw, lo), hi))
        return int(min(max(round(raw), lo), hi))

    @property
    def band(self) -> float:
        """The noise allowed beyond the range, in the unit."""
        return self.band_counts * abs(self.scale)

    def in_range(self, value: float) -> bool:
        """Whether ``value`` (in the unit) lies inside the sensor's range.

        Widened by its band of noise.
        """
        return math.isfinite(value) and self.low - self.band <= value <= self.high + self.band

    def out_of_range(self, value: float) -> str:
        """Return the message for a reading outside the range.

        The sensor, the value, the range and its band, and the tare it was read after.
        """
        tare = f"; tared at {self.tared_counts:.1f} counts (offset {self.offset:.6g} " \
               f"{self.unit})" if self.tared_counts is not None else ""
        return (f"{self.name} sensor: reads {value:.6g} {self.unit}, outside its range "
                f"{self.low:g} to {self.high:g} {self.unit} and the {self.band_counts:g} counts "
                f"({self.band:.3g} {self.unit}) of noise it allows either side{tare}")


def parse_sensors(raw, source, taken):
    """Return the ``[inputs.*]`` tables of a profile, checked.

    A tuple of SensorInput; InvalidSetting naming the key. taken: the (function, register)
    pairs the output and the monitor input already use.
    """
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
            for register in range(sensor.register, sensor.register + sensor.width):
                key = (sensor.function, register)
                if key in used:
                    also = "" if register == sensor.register else \
                        f" ({sensor.kind} takes registers {sensor.register} and {register})"
                    raise InvalidSetting(f"{source}: inputs.{name}.register = "
                                         f"{sensor.register}{also}: already the "
                                         f"{used[key]}'s (function {sensor.function})")
            for register in range(sensor.register, sensor.register + sensor.width):
                used[(sensor.function, register)] = f"{name} sensor"
            out.append(sensor)
    return tuple(out)


_DEFAULTS = {"function": 4, "offset": 0.0, "type": "uint16", "word_order": "big",
             "band_counts": RANGE_BAND_COUNTS, "tared_counts": None}


def _typed_key(where, key, kind, value):
    """One key's value, checked for its kind; InvalidSetting naming it."""
    if value is None and key == "tared_counts":
        return None
    if kind is str:
        choices = TYPES if key == "type" else WORD_ORDERS
        if value not in choices:
            raise InvalidSetting(f"{where}.{key} = {value!r}: one of "
                                 f"{', '.join(map(repr, choices))}")
        return value
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
        (kind is float or isinstance(value, int))
    if not ok or (kind is float and not math.isfinite(value)):
        raise InvalidSetting(f"{where}.{key} = {value!r}: must be a finite "
                             f"{'integer' if kind is int else 'number'}")
    return kind(value)


def _sensor(name, unit, given, where):
    if not isinstance(given, dict):
        raise InvalidSetting(f"{where} must be a table")
    extra = sorted(set(given) - set(_KEYS))
    if extra:
        raise InvalidSetting(f"{where}.{extra[0]}: unknown key; known: {', '.join(_KEYS)}")
    for key in ("register", "scale", "min", "max"):
        if key not in given:
            raise InvalidSetting(f"{where}.{key} is required")
    values = {key: _typed_key(where, key, kind, given.get(key, _DEFAULTS.get(key)))
              for key, kind in _KEYS.items()}
    _check_sensor(values, given, unit, where)
    return SensorInput(name, unit, values["function"], values["register"], values["scale"],
                       values["offset"], values["min"], values["max"], values["type"],
                       values["word_order"], values["band_counts"], values["tared_counts"])


def _check_sensor(values, given, unit, where):
    """Check a sensor's keys against each other and its register's range."""
    if values["function"] not in (3, 4):
        raise InvalidSetting(f"{where}.function = {values['function']}: 3 (holding) or 4 "
                             "(input registers)")
    width = TYPES[values["type"]][2]
    if not 0 <= values["register"] <= REGISTER_MAX - width + 1:
        raise InvalidSetting(f"{where}.register = {values['register']}: 0 to "
                             f"{REGISTER_MAX - width + 1}"
                             + (f" ({values['type']} takes two registers)" if width > 1 else ""))
    if "word_order" in given and width == 1:
        raise InvalidSetting(f"{where}.word_order: only a 32-bit type has a word order")
    if values["scale"] == 0.0:
        raise InvalidSetting(f"{where}.scale = 0: the {unit} per count must not be 0")
    if values["band_counts"] < 0.0:
        raise InvalidSetting(f"{where}.band_counts = {values['band_counts']!r}: must be >= 0")
    if not values["min"] < values["max"]:
        raise InvalidSetting(f"{where}: min = {values['min']!r} {unit} is not below max = "
                             f"{values['max']!r} {unit}")
    raw_lo, raw_hi, _ = TYPES[values["type"]]
    lo, hi = sorted((values["offset"] + values["scale"] * raw_lo,
                     values["offset"] + values["scale"] * raw_hi))
    if values["min"] < lo or values["max"] > hi:
        raise InvalidSetting(f"{where}: the range {values['min']:g} to {values['max']:g} {unit} "
                             f"lies outside what the register can show ({lo:g} to {hi:g} "
                             f"{unit} at this scale and offset)")
