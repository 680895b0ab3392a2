"""Device profiles: the register map of a Modbus analogue I/O module, as data.

A real K8P takes 0-10 V, so a Modbus RTU path drives it through an RS-485
analogue-output module: its output channel is the regulator's command input
and, where it has one, an analogue input reads the regulator's monitor
output. Which registers, function codes and scalings a module uses differ
from module to module, so they live in a small TOML file
(devices/generic_ao.toml ships one; docs/control.md, "Modbus"):

    [module]     name, unit_id, baud, parity, stopbits, bytesize, watchdog_s, echo
    [output]     function (6 or 16), register, counts_per_volt (or counts_per_ma),
                 offset_counts, max_counts, safe_counts
    [input]      function (3 or 4), register, counts_per_volt (or counts_per_ma),
                 offset_counts   (optional)
    [regulator]  volts_at_zero, volts_full_scale (or milliamps_at_zero,
                 milliamps_full_scale for a 4-20 mA loop), pressure_full_scale_kpa
    [inputs.*]   a rig's sensors (sensors.py)
"""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass

from ..errors import InvalidSetting
from .sensors import REGISTER_MAX, SensorInput, parse_sensors

_SCHEMA = {
    "module": {"name": str, "unit_id": int, "baud": int, "parity": str, "stopbits": int,
               "bytesize": int, "watchdog_s": float, "echo": bool},
    "output": {"function": int, "register": int, "counts_per_volt": float,
               "counts_per_ma": float, "offset_counts": float, "max_counts": int,
               "safe_counts": int},
    "input": {"function": int, "register": int, "counts_per_volt": float,
              "counts_per_ma": float, "offset_counts": float},
    "regulator": {"volts_full_scale": float, "volts_at_zero": float,
                  "milliamps_full_scale": float, "milliamps_at_zero": float,
                  "pressure_full_scale_kpa": float},
}
_REQUIRED = {"module": ("unit_id", "baud"), "output": ("register", "max_counts"),
             "regulator": ("pressure_full_scale_kpa",)}
# the regulator's command signal: a voltage or a current loop, each with its
# keys (a scale of the output and the input per unit of that signal)
SIGNALS = {"V": ("volts", "counts_per_volt"), "mA": ("milliamps", "counts_per_ma")}
BAUDS = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200)
SAFE_COUNTS_MAX = 1
# The coarsest step a profile may have, as a fraction of the stream's ceiling
# (assumed: at the paper's 5-10 kPa, 0.5 % of a 20 kPa ceiling is 100 Pa, 1-2 %
# of the pressure, the size of the force errors the paper reports).
RESOLUTION_FRACTION = 0.005


@dataclass(frozen=True)
class DeviceProfile:
    """An analogue I/O module's register map and scalings.

    As a profile file gives them (:func:`load_profile` reads and checks one).

    The command signal is a voltage or a current (``signal_unit``): the
    regulator takes ``signal_at_zero`` for 0 Pa and ``signal_full_scale``
    for its full scale (0-10 V; 4-20 mA; 0.5-4.5 V), and the module's output
    register holds ``out_offset_counts + out_counts_per_unit * signal``
    (its input register, the monitor, likewise with the ``in_`` figures).

    Attributes
    ----------
    name : str
        The module, for people.
    unit_id, baud, parity, stopbits, bytesize : int or str
        The RS-485 line and the module's Modbus address.
    watchdog_s : float
        s, the module's own watchdog: with no write for this long it drives
        its output to ``out_safe_counts``.
    echo : bool
        The line echoes each request (a 2-wire RS-485 adapter that hears
        itself): the driver reads and checks the echo before the reply.
    out_function, out_register : int
        The function code (6 or 16) and register of the output channel.
    out_counts_per_unit, out_offset_counts : float
        The output's scaling: counts per volt (or mA), and the counts at 0.
    out_max_counts, out_safe_counts : int
        The output's largest value and the one that vents the regulator
        (it commands 0 Pa: on a 4-20 mA line, the counts of 4 mA).
    in_function, in_register : int
        The analogue input that reads the regulator's monitor output
        (function 3 or 4; 0: no input).
    in_counts_per_unit, in_offset_counts : float
        The input's scaling, as the output's.
    signal_unit : str
        "V" or "mA".
    signal_at_zero, signal_full_scale : float
        The regulator's command (and monitor) signal at 0 Pa and at its
        full scale, in ``signal_unit``.
    pressure_full_scale_pa : float
        Pa, the regulator's full scale.
    path : str
        The file the profile came from.
    sensors : tuple of SensorInput
        The rig's sensors on the module's inputs, if the profile names any.
    """

    name: str
    unit_id: int
    baud: int
    parity: str
    stopbits: int
    bytesize: int
    watchdog_s: float
    out_function: int
    out_register: int
    out_counts_per_unit: float
    out_max_counts: int
    out_safe_counts: int
    in_function: int  # 0: no analogue input
    in_register: int
    in_counts_per_unit: float
    signal_full_scale: float
    pressure_full_scale_pa: float
    path: str = ""
    sensors: tuple = ()  # SensorInput of [inputs.height] and [inputs.force] (sensors.py)
    echo: bool = False
    out_offset_counts: float = 0.0
    in_offset_counts: float = 0.0
    signal_unit: str = "V"
    signal_at_zero: float = 0.0

    # ----------------------------------------------------------- scalings
    def _signal(self, pressure_pa: float) -> float:
        span = self.signal_full_scale - self.signal_at_zero
        return self.signal_at_zero + pressure_pa / self.pressure_full_scale_pa * span

    def _pressure(self, signal: float) -> float:
        span = self.signal_full_scale - self.signal_at_zero
        return (signal - self.signal_at_zero) / span * self.pressure_full_scale_pa

    @property
    def zero_counts(self) -> int:
        """The output's counts for 0 Pa (0 on a 0-10 V line; 4 mA's on a 4-20 mA one)."""
        return math.ceil(self.out_offset_counts + self.out_counts_per_unit * self.signal_at_zero
                         - 1e-9)

    def counts_for(self, pressure_pa: float) -> int:
        """Output counts for a pressure, rounded down.

        Never above the asked pressure (a ceiling kept to the letter), never below 0 Pa's
        counts or past max_counts.

        Parameters
        ----------
        pressure_pa : float
            Pa.

        Returns
        -------
        int
        """
        exact = self.out_offset_counts + self.out_counts_per_unit * self._signal(pressure_pa)
        return min(max(math.floor(exact + 1e-9), self.zero_counts), self.out_max_counts)

    def pressure_of_output(self, counts: int) -> float:
        """Return the pressure (Pa) that ``counts`` on the output command."""
        return self._pressure((counts - self.out_offset_counts) / self.out_counts_per_unit)

    def pressure_of_input(self, counts: int) -> float:
        """Return the pressure (Pa) that ``counts`` read on the input mean."""
        return self._pressure((counts - self.in_offset_counts) / self.in_counts_per_unit)

    def input_counts(self, pressure_pa: float) -> int:
        """Return the input's counts for a monitored pressure ``pressure_pa``.

        Return the input's counts for a monitored pressure ``pressure_pa`` (Pa; what a
        simulated module serves), the signal clipped to the regulator's range.
        """
        lo, hi = sorted((self.signal_at_zero, self.signal_full_scale))
        signal = min(max(self._signal(pressure_pa), lo), hi)
        counts = round(self.in_offset_counts + signal * self.in_counts_per_unit)
        return int(min(max(counts, 0), REGISTER_MAX))

    @property
    def resolution_pa(self) -> float:
        """The pressure of one output count."""
        return self.pressure_of_output(1) - self.pressure_of_output(0)

    def sensor(self, name: str) -> SensorInput | None:
        """Return the SensorInput called ``name`` ("height", "force"), or None."""
        return next((s for s in self.sensors if s.name == name), None)

    @property
    def has_input(self) -> bool:
        """Whether the profile reads the regulator's monitor output back."""
        return self.in_function != 0

    def byte_time_s(self) -> float:
        """One byte on the line: start, data, parity and stop bits."""
        return (1 + self.bytesize + (self.parity != "N") + self.stopbits) / self.baud

    def inputs(self, sensors: bool = True) -> list:
        """Return the input registers a tick reads, as (name, function, register, width).

        The monitor ("monitor") and, with ``sensors``, each sensor.
        """
        out = [("monitor", self.in_function, self.in_register, 1)] if self.has_input else []
        if sensors:
            out += [(s.name, s.function, s.register, s.width) for s in self.sensors]
        return out

    def exchange_time_s(self, sensors: bool = False, merged: bool = True) -> float:
        """Return the RS-485 line's floor for one tick.

        Write the output (8 bytes out, 8 back; 11 out for function 16) and read the inputs
        (8 bytes out, 5 + 2 per register back, a read per block of contiguous registers of
        one function, or one a register with ``merged=False``), each frame followed by the
        3.5-character silence that ends an RTU frame (1.75 ms fixed above 19200 baud, as
        the Modbus serial line spec sets; a line's local echo is heard as the request goes,
        and takes no time of its own). ``sensors``: the rig's sensors too.
        """
        from .modbus_plan import read_blocks
        reads = read_blocks(self.inputs(sensors), merged)
        write = 11 if self.out_function == 16 else 8
        frames = [write, 8] + [x for block in reads for x in (8, 5 + 2 * block.quantity)]
        gap = 3.5 * self.byte_time_s() if self.baud <= 19200 else 1.75e-3
        return sum(frames) * self.byte_time_s() + len(frames) * gap


def _typed(where, value, kind):
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if (isinstance(value, bool) and kind is not bool) or not isinstance(value, kind):
        raise InvalidSetting(f"{where} = {value!r}: must be {kind.__name__}")
    if kind is float and not math.isfinite(value):
        raise InvalidSetting(f"{where} = {value!r}: must be finite")
    return value


def _signal_of(o, i, r, check):
    """Return the command signal's unit and its (at zero, full scale) from [regulator].

    And the scale keys of [output] and [input] that go with it.
    """
    kinds = [unit for unit, (stem, _) in SIGNALS.items()
             if f"{stem}_full_scale" in r or f"{stem}_at_zero" in r]
    check(len(kinds) == 1, "[regulator] needs volts_full_scale (a 0-10 V or 0.5-4.5 V command) "
                           "or milliamps_full_scale (4-20 mA), not both")
    unit = kinds[0]
    stem, scale_key = SIGNALS[unit]
    check(f"{stem}_full_scale" in r, f"regulator.{stem}_full_scale is required")
    at_zero, full = r.get(f"{stem}_at_zero", 0.0), r[f"{stem}_full_scale"]
    check(0.0 <= at_zero < full, f"regulator.{stem}_at_zero = {at_zero:g} must be >= 0 and "
                                 f"below {stem}_full_scale = {full:g}")
    for sec, d in (("output", o), ("input", i)):
        if not d:
            continue
        other = SIGNALS["mA" if unit == "V" else "V"][1]
        check(other not in d, f"{sec}.{other}: the regulator's signal is in {unit} "
                              f"({stem}_full_scale); use {sec}.{scale_key}")
        check(scale_key in d, f"{sec}.{scale_key} is required")
        check(d[scale_key] > 0, f"{sec}.{scale_key} must be > 0")
    return unit, scale_key, at_zero, full


def _check_scalings(o, i, r, check):
    """Return the output's and input's counts against the regulator's scale.

    The signal's unit and span, and the safe counts, checked.
    """
    unit, key, at_zero, full = _signal_of(o, i, r, check)
    check(0 < o["max_counts"] <= REGISTER_MAX,
          f"output.max_counts = {o['max_counts']}: 1 to {REGISTER_MAX}")
    check(r["pressure_full_scale_kpa"] > 0, "regulator scalings must be > 0")
    per_unit, offset = o[key], o.get("offset_counts", 0.0)
    per_count = r["pressure_full_scale_kpa"] * 1e3 / ((full - at_zero) * per_unit)
    zero = offset + per_unit * at_zero
    safe = o.get("safe_counts", math.ceil(zero - 1e-9))
    # the safe output is what a vent writes and the module's watchdog sets:
    # it must command no pressure (to within one count, a DAC's zero offset)
    check(0 <= zero <= REGISTER_MAX, f"output.offset_counts = {offset:g}: 0 Pa would be "
                                     f"{zero:g} counts, outside a register's 0 to {REGISTER_MAX}")
    check(0 <= safe - zero <= SAFE_COUNTS_MAX + 1e-9,
          f"output.safe_counts = {safe}: commands {(safe - zero) * per_count * 1e-3:.4g} kPa; "
          f"the safe output must command 0 Pa ({zero:g} counts, or at most "
          f"{SAFE_COUNTS_MAX} count above)")
    if i and key in i:
        top = i.get("offset_counts", 0.0) + full * i[key]
        check(1.0 <= top <= REGISTER_MAX,
              f"input.{key} = {i[key]!r}: the regulator's full scale would read "
              f"{top:.4g} counts, outside the 1 to {REGISTER_MAX} a register holds")
    check((o["max_counts"] - offset) / per_unit <= full * (1 + 1e-12),
          f"output.max_counts / {key} = {(o['max_counts'] - offset) / per_unit:g} {unit} "
          f"exceeds the regulator's {full:g} {unit}")
    return safe, unit, key, at_zero, full


def _check_line(m, check) -> None:
    """Read [module]: the unit id and the serial line's settings."""
    check(1 <= m["unit_id"] <= 247, f"module.unit_id = {m['unit_id']}: 1 to 247")
    check(m["baud"] in BAUDS, f"module.baud = {m['baud']}: one of {BAUDS}")
    check(m.get("parity", "N") in ("N", "E", "O"), f"module.parity = {m.get('parity')!r}: N, E "
                                                   "or O")
    check(m.get("stopbits", 1) in (1, 2), f"module.stopbits = {m.get('stopbits')}: 1 or 2")
    check(m.get("bytesize", 8) in (7, 8), f"module.bytesize = {m.get('bytesize')}: 7 or 8")
    check(m.get("watchdog_s", 0.5) > 0, f"module.watchdog_s = {m.get('watchdog_s')!r}: must "
                                        "be > 0")


def _sections(raw, source):
    """Each known section's keys, typed; InvalidSetting naming an unknown or missing key."""
    unknown = set(raw) - set(_SCHEMA) - {"inputs"}
    if unknown:
        raise InvalidSetting(f"{source}: unknown section(s) {sorted(unknown)}")
    got = {}
    for section, fields in _SCHEMA.items():
        given = raw.get(section, {})
        if not isinstance(given, dict):
            raise InvalidSetting(f"{source}: [{section}] must be a table")
        for key in given:
            if key not in fields:
                raise InvalidSetting(f"{source}: {section}.{key}: unknown key")
        for key in _REQUIRED.get(section, ()):
            if key not in given:
                raise InvalidSetting(f"{source}: {section}.{key} is required")
        got[section] = {k: _typed(f"{source}: {section}.{k}", v, fields[k])
                        for k, v in given.items()}
    return got


def parse_profile(raw: dict, source: str = "device profile") -> DeviceProfile:
    """Return a DeviceProfile from a parsed TOML dict; InvalidSetting naming the key."""
    got = _sections(raw, source)
    m, o, i, r = (got[s] for s in ("module", "output", "input", "regulator"))

    def check(ok, what: str):
        if not ok:
            raise InvalidSetting(f"{source}: {what}")
    _check_line(m, check)
    out_fn = o.get("function", 6)
    check(out_fn in (6, 16), f"output.function = {out_fn}: 6 (write single register) or 16 "
                             "(write multiple registers)")
    for sec, d in (("output", o), ("input", i)):
        if "register" in d:
            check(0 <= d["register"] <= REGISTER_MAX,
                  f"{sec}.register = {d['register']}: 0 to {REGISTER_MAX}")
    in_fn = i.get("function", 4) if i else 0
    if i:
        check(in_fn in (3, 4), f"input.function = {in_fn}: 3 (holding) or 4 (input registers)")
        check("register" in i, "input.register is required with an [input] section")
    safe, unit, key, at_zero, full = _check_scalings(o, i, r, check)
    # the output is a holding register (read with function 3)
    taken = {(3, o["register"]): "output", (in_fn, i.get("register")): "regulator's monitor"}
    sensors = parse_sensors(raw.get("inputs", {}), source, taken)
    return DeviceProfile(
        sensors=sensors, echo=m.get("echo", False),
        name=m.get("name", "analogue output module"), unit_id=m["unit_id"], baud=m["baud"],
        parity=m.get("parity", "N"), stopbits=m.get("stopbits", 1),
        bytesize=m.get("bytesize", 8), watchdog_s=m.get("watchdog_s", 0.5),
        out_function=out_fn, out_register=o["register"],
        out_counts_per_unit=o[key], out_offset_counts=o.get("offset_counts", 0.0),
        out_max_counts=o["max_counts"], out_safe_counts=safe, in_function=in_fn,
        in_register=i.get("register", 0), in_counts_per_unit=i.get(key, 1.0),
        in_offset_counts=i.get("offset_counts", 0.0), signal_unit=unit,
        signal_at_zero=at_zero, signal_full_scale=full,
        pressure_full_scale_pa=r["pressure_full_scale_kpa"] * 1e3, path=source)


def check_reach(profile: DeviceProfile, ceiling_pa: float) -> None:
    """Refuse a profile whose module cannot command the pressures up to the ceiling.

    Or only in steps coarser than RESOLUTION_FRACTION of it (on output or input);
    InvalidSetting naming the profile's keys.

    Parameters
    ----------
    profile : DeviceProfile
    ceiling_pa : float
        Pa, the highest pressure the stream may command.
    """
    where = profile.path or "device profile"
    key = SIGNALS[profile.signal_unit][1]
    top = profile.pressure_of_output(profile.out_max_counts)
    if top < ceiling_pa * (1 - 1e-12):
        raise InvalidSetting(
            f"{where}: output.max_counts = {profile.out_max_counts} at {key} = "
            f"{profile.out_counts_per_unit:g} commands at most {top:.4g} Pa, below the "
            f"{ceiling_pa:g} Pa ceiling")
    step = ceiling_pa * RESOLUTION_FRACTION
    for section, scale, per_count in (
            ("output", profile.out_counts_per_unit, profile.resolution_pa),
            ("input", profile.in_counts_per_unit,
             profile.pressure_of_input(1) - profile.pressure_of_input(0)
             if profile.has_input else 0.0)):
        if per_count > step:
            raise InvalidSetting(
                f"{where}: {section}.{key} = {scale:g} gives {per_count:.4g} Pa "
                f"per count, coarser than {step:g} Pa ({100 * RESOLUTION_FRACTION:g} % of the "
                f"{ceiling_pa:g} Pa ceiling)")


def load_profile(path: str | os.PathLike) -> DeviceProfile:
    """Load a device profile (a module's register map) from a TOML file.

    Return a device profile file, or a shipped profile's name (``generic_ao``,
    ``generic_aio_rig``: ``membrane-actuator data`` lists them).
    """
    if path is None:
        raise InvalidSetting("device profile: none given (a register map TOML file, e.g. the "
                             "shipped devices/generic_ao.toml)")
    raw, path = read_device_file(path, "device profile")
    return parse_profile(raw, path)


def read_device_file(path, what: str) -> tuple[dict, str]:
    """Return (the TOML tables, the path) of a device file or a shipped one's name.

    InvalidSetting naming ``what`` for a missing, oversized or unreadable file.
    """
    from membrane.shipped_names import resolve
    path = resolve(path, "devices")
    if not os.path.exists(path):
        raise InvalidSetting(f"{what} {path!r}: no such file")
    from membrane.io import TEXT_LIMIT, read_limited
    data = read_limited(path, TEXT_LIMIT, InvalidSetting, what)
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InvalidSetting(f"{what} {path!r}: not a readable TOML file: {exc}") from None
    return raw, str(os.fspath(path))


def profile_for_options(path: str | os.PathLike,
                        unit_id: int | None) -> tuple[DeviceProfile, int | None]:
    """Return the --device-profile FILE and --unit-id N of a command line, checked.

    (DeviceProfile, unit id or None); InvalidSetting naming the flag.
    """
    try:
        device = load_profile(path)
    except InvalidSetting as exc:
        raise InvalidSetting(f"--device-profile: {exc}") from None
    if unit_id is not None and not 1 <= unit_id <= 247:
        raise InvalidSetting(f"--unit-id {unit_id}: 1 to 247")
    return device, unit_id
