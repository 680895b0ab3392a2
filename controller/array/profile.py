"""Array profiles: several membranes on one I/O module (issue 41).

A soft gripper's fingers, a haptic display's cells, a multi-chamber
actuator's chambers: each membrane has its own regulator, sensors, geometry
and table, and they share one analogue I/O module (and one air supply). An
array profile is a device profile (register_map.py) with the module once and
one ``[[channel]]`` table per actuator::

    [module]              as a device profile's: the line and the module's unit
    [[channel]]           name (a letter, then letters, digits or _), table
                          (a shipped name or a path; default: made for the
                          channel's membrane on first use, as the default table is)
      [channel.output]    as a device profile's [output]
      [channel.input]     its [input] (the regulator's monitor)
      [channel.regulator] its [regulator]
      [channel.inputs.*]  its sensors (height, force); a channel without a height
                          sensor takes its height from the schedule
      [channel.membrane]  radius_mm, thickness_mm (default: the paper's 15 and 2),
                          material (a spec, "mooney-rivlin:c1=8045,c2=5015") or
                          material_file (a fitted [material] file, by the profile's
                          folder); default: Ecoflex 00-50

Every channel is checked as a device profile is (its scaling, its ceiling,
its sensors), and across channels: names unique, no register used twice
(the outputs are holding registers, read back with function 3; the monitors
and sensors by their functions), every channel on the one module's line.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

from ..errors import InvalidSetting
from ..link.register_map import DeviceProfile, check_reach, parse_profile, read_device_file

CHANNELS_MAX = 32  # a module's channels: 8 on the shipped one; more needs several modules
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")  # a log's column prefix
_CHANNEL_KEYS = {"name", "table", "output", "input", "regulator", "inputs", "membrane"}
_MEMBRANE_KEYS = {"radius_mm": float, "thickness_mm": float, "material": str,
                  "material_file": str}


@dataclass(frozen=True)
class MembraneOfChannel:
    """``[channel.membrane]``: the sheet's geometry and material.

    Attributes
    ----------
    radius_mm, thickness_mm : float
        The clamped radius and the sheet's thickness, mm.
    material : str or None
        A material spec (``membrane.materials.parse_material``).
    material_file : str or None
        A fitted ``[material]`` file (what ``fit`` writes), as an absolute path.
    """

    radius_mm: float = 15.0
    thickness_mm: float = 2.0
    material: str | None = None
    material_file: str | None = None

    def membrane(self):
        """Return the channel's Membrane (SI), its material read now."""
        from membrane import Membrane
        from membrane.materials import check_stable, parse_material, read_material_file
        law = None
        if self.material is not None:
            law = check_stable(parse_material(self.material))
        elif self.material_file is not None:
            law = check_stable(read_material_file(self.material_file))
        return Membrane(self.radius_mm * 1e-3, self.thickness_mm * 1e-3, law)


@dataclass(frozen=True)
class Channel:
    """One actuator of an array: its name, register map, membrane and table.

    Attributes
    ----------
    name : str
        The channel's name, the prefix of its log columns and schedule columns.
    device : DeviceProfile
        Its output, monitor input, regulator scaling and sensors, on the
        array's module (the module's line and unit are the array's).
    membrane : MembraneOfChannel
        Its sheet.
    table : str or None
        Its table, a shipped name or a path as given (None: made for its
        membrane on first use, :func:`controller.array.tables.channel_table`).
    """

    name: str
    device: DeviceProfile
    membrane: MembraneOfChannel
    table: str | None = None

    @property
    def senses_height(self) -> bool:
        """Whether the channel has a height sensor (else the schedule gives its height)."""
        return self.device.sensor("height") is not None

    @property
    def senses_force(self) -> bool:
        """Whether the channel has a load cell."""
        return self.device.sensor("force") is not None


@dataclass(frozen=True)
class ArrayProfile:
    """An array profile: the module once, and its channels in the file's order.

    Attributes
    ----------
    name : str
        The module, for people.
    channels : tuple of Channel
        One per ``[[channel]]``.
    path : str
        The file the profile came from.
    """

    name: str
    channels: tuple
    path: str = ""

    @property
    def names(self) -> tuple:
        """The channels' names, in order."""
        return tuple(c.name for c in self.channels)

    @property
    def module(self) -> DeviceProfile:
        """The first channel's profile: the line and unit every channel shares."""
        return self.channels[0].device

    def membranes(self) -> list:
        """Return every channel's Membrane, in order (``membrane.sweep_channels`` takes them)."""
        return [c.membrane.membrane() for c in self.channels]

    def channel(self, name: str) -> Channel:
        """Return the channel called ``name``; InvalidSetting naming the known ones."""
        for c in self.channels:
            if c.name == name:
                return c
        raise InvalidSetting(f"{self.path}: no channel {name!r}; its channels: "
                             f"{', '.join(self.names)}")

    def inputs(self, sensors: bool = True) -> list:
        """Every input register a tick reads, as (``channel.input``, function, register, width)."""
        return [(f"{c.name}.{name}", function, register, width)
                for c in self.channels
                for name, function, register, width in c.device.inputs(sensors)]

    def check_reach(self, ceiling_pa: float) -> None:
        """Refuse a channel that cannot command up to ``ceiling_pa`` finely enough."""
        for c in self.channels:
            check_reach(c.device, ceiling_pa)

    def exchange_time_s(self, sensors: bool = True) -> float:
        """Return the RS-485 line's floor for one tick of the whole array.

        Every output written (one function 16 write per run of contiguous outputs that all
        allow it, function 6 for the rest) and every input read (one request per block of
        contiguous registers of one function), each frame followed by the silence that
        ends it (register_map.DeviceProfile.exchange_time_s's rules).
        """
        from ..link.modbus_plan import read_blocks
        from .plan import write_runs
        m = self.module
        frames = []
        for run in write_runs(self.channels):
            frames += [9 + 2 * len(run.channels), 8] if run.function == 16 else [8, 8]
        for block in read_blocks(self.inputs(sensors)):
            frames += [8, 5 + 2 * block.quantity]
        gap = 3.5 * m.byte_time_s() if m.baud <= 19200 else 1.75e-3
        return sum(frames) * m.byte_time_s() + len(frames) * gap


def _typed_membrane(given, where, folder):
    if not isinstance(given, dict):
        raise InvalidSetting(f"{where} must be a table")
    extra = sorted(set(given) - set(_MEMBRANE_KEYS))
    if extra:
        raise InvalidSetting(f"{where}.{extra[0]}: unknown key; known: "
                             f"{', '.join(_MEMBRANE_KEYS)}")
    values = {}
    for key, kind in _MEMBRANE_KEYS.items():
        if key not in given:
            continue
        value = given[key]
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise InvalidSetting(f"{where}.{key} = {value!r}: must be a number > 0")
            value = float(value)
        elif not isinstance(value, str) or not value:
            raise InvalidSetting(f"{where}.{key} = {value!r}: must be a non-empty string")
        values[key] = value
    if "material" in values and "material_file" in values:
        raise InvalidSetting(f"{where}: material and material_file: give one of them")
    if "material_file" in values:
        path = os.path.join(folder, values["material_file"])
        if not os.path.isfile(path):
            raise InvalidSetting(f"{where}.material_file = {values['material_file']!r}: no "
                                 f"such file ({path})")
        values["material_file"] = os.path.abspath(path)
    spec = MembraneOfChannel(**values)
    try:
        spec.membrane()  # the material parses, is stable, the geometry is in range
    except (ValueError, ArithmeticError, OSError) as exc:  # (InvalidInputError is a ValueError)
        raise InvalidSetting(f"{where}: {exc}") from None
    return spec


def _channel(raw, module, where, folder):
    if not isinstance(raw, dict):
        raise InvalidSetting(f"{where} must be a table")
    extra = sorted(set(raw) - _CHANNEL_KEYS)
    if extra:
        raise InvalidSetting(f"{where}.{extra[0]}: unknown key; known: "
                             f"{', '.join(sorted(_CHANNEL_KEYS))}")
    name = raw.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise InvalidSetting(f"{where}.name = {name!r}: a letter, then up to 31 letters, "
                             "digits or _ (it prefixes the channel's log columns)")
    where = f"{where} ({name})"
    table = raw.get("table")
    if table is not None and (not isinstance(table, str) or not table):
        raise InvalidSetting(f"{where}.table = {table!r}: a shipped table's name or a path")
    if table is not None and not os.path.isabs(table) and os.sep in table:
        table = os.path.join(folder, table)
    device = parse_profile({"module": module, "output": raw.get("output", {}),
                            "input": raw.get("input", {}),
                            "regulator": raw.get("regulator", {}),
                            "inputs": raw.get("inputs", {})}, where)
    membrane = _typed_membrane(raw.get("membrane", {}), f"{where}.membrane", folder)
    return Channel(name, device, membrane, table)


def _registers(channel):
    """Every (space, register) a channel uses, with what uses it.

    The output is a holding register (function 3's space); the monitor and sensors are in
    their functions' spaces.
    """
    d = channel.device
    used = {(3, d.out_register): "output"}
    if d.has_input:
        used[(d.in_function, d.in_register)] = "monitor input"
    for s in d.sensors:
        for r in range(s.register, s.register + s.width):
            used[(s.function, r)] = f"{s.name} sensor"
    return used


def parse_array(raw: dict, source: str = "array profile") -> ArrayProfile:
    """Return an ArrayProfile from a parsed TOML dict; InvalidSetting naming the key."""
    unknown = sorted(set(raw) - {"module", "channel"})
    if unknown:
        hint = " (an array profile has [module] and [[channel]] tables; a single regulator's " \
               "[output] goes inside a [[channel]])" if set(unknown) & {"output", "input",
                                                                       "regulator", "inputs"} \
            else ""
        raise InvalidSetting(f"{source}: unknown section(s) {unknown}{hint}")
    module = raw.get("module")
    if not isinstance(module, dict):
        raise InvalidSetting(f"{source}: [module] is required (the line and the unit id)")
    channels_raw = raw.get("channel")
    if not isinstance(channels_raw, list) or not channels_raw:
        raise InvalidSetting(f"{source}: no [[channel]] tables: an array needs at least one")
    if len(channels_raw) > CHANNELS_MAX:
        raise InvalidSetting(f"{source}: {len(channels_raw)} channels: at most {CHANNELS_MAX} "
                             "on one module")
    folder = os.path.dirname(os.path.abspath(source)) if source != "array profile" else "."
    channels: list[Channel] = []
    used: dict = {}
    for k, ch in enumerate(channels_raw):
        channel = _channel(ch, module, f"{source}: channel[{k}]", folder)
        if channel.name in {c.name for c in channels}:
            raise InvalidSetting(f"{source}: channel[{k}].name = {channel.name!r}: already "
                                 "another channel's")
        for key, what in _registers(channel).items():
            if key in used:
                other, its = used[key]
                raise InvalidSetting(
                    f"{source}: channel {channel.name!r}'s {what} is register {key[1]} "
                    f"(function {key[0]}'s space), already channel {other!r}'s {its}")
            used[key] = (channel.name, what)
        channels.append(channel)
    name = module.get("name", "analogue I/O module")
    return ArrayProfile(name=str(name), channels=tuple(channels), path=source)


def load_array(path: str | os.PathLike) -> ArrayProfile:
    """Load an array profile from a TOML file, or a shipped one by name (``gripper3_rig``)."""
    if path is None:
        raise InvalidSetting("array profile: none given (a TOML file with [module] and "
                             "[[channel]] tables, e.g. the shipped devices/gripper3_rig.toml)")
    raw, path = read_device_file(path, "array profile")
    return parse_array(raw, path)
