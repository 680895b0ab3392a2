"""Calibrating a rig's sensors from its own readings (issue 27, item 5).

With the plate resting and the regulator vented (read back as vented):

- the force sensor's zero (a tare): the offset that makes the mean reading 0 N;
- its span from one known mass on the load cell: the scale that makes the
  mean reading, less the zero, m g (standard gravity; the zero is the
  profile's, so tare first);
- the height sensor's offset from one known height: the offset that makes
  the mean reading that height (its scale is the sensor's datasheet's).

The result is a copy of the profile's text with those keys changed, every
comment kept, checked by parsing it again.
"""
import math
import re
import statistics

from ..errors import InvalidSetting, SensorFault

G_STANDARD = 9.80665  # m/s^2, standard gravity (ISO 80000-3): a mass's weight
READS = 20  # reads averaged per figure: the counts' noise falls by sqrt(READS)


def read_counts(driver, sensor, reads=READS):
    """(mean, standard deviation) of ``reads`` reads of a sensor's register,
    in counts (the profile's scale and offset are what is being set)."""
    counts = [driver.read_sensor_counts(sensor) for _ in range(int(reads))]
    return statistics.fmean(counts), (statistics.stdev(counts) if len(counts) > 1 else 0.0)


def tare(sensor, mean_counts):
    """{"offset": N}: the force sensor reads 0 at ``mean_counts``."""
    return {"offset": -sensor.scale * mean_counts}


def span(sensor, mean_counts, mass_kg):
    """{"scale": N per count, "offset": N}: ``mass_kg`` on the load cell reads
    its weight, the zero (the counts of the profile's 0 N) kept at 0 N."""
    zero = -sensor.offset / sensor.scale
    if not (math.isfinite(mass_kg) and mass_kg > 0.0):
        raise InvalidSetting(f"mass {mass_kg!r} kg: must be finite and > 0")
    if abs(mean_counts - zero) < 1.0:
        raise SensorFault(f"force sensor: reads {mean_counts:.1f} counts with the mass on and "
                          f"{zero:.1f} at its zero: the mass does not move it (is it on the "
                          "load cell? was it tared with the mass on?)")
    scale = mass_kg * G_STANDARD / (mean_counts - zero)
    return {"scale": scale, "offset": -scale * zero}


def height_offset(sensor, mean_counts, height_m):
    """{"offset": m}: the height sensor reads ``height_m`` at ``mean_counts``."""
    if not (math.isfinite(height_m) and height_m >= 0.0):
        raise InvalidSetting(f"height {height_m!r} m: must be finite and >= 0")
    return {"offset": height_m - sensor.scale * mean_counts}


def within_register(sensor, values):
    """``values`` with the sensor's range narrowed, where a new scale or
    offset puts an end of it past what the register can show (a sensor whose
    0 V now reads 0.01 mm cannot show 0 mm): ``min``/``max`` added."""
    scale = values.get("scale", sensor.scale)
    offset = values.get("offset", sensor.offset)
    raw_lo, raw_hi = sensor.raw_range
    lo, hi = sorted((offset + scale * raw_lo, offset + scale * raw_hi))
    out = dict(values)
    if sensor.low < lo:
        out["min"] = lo
    if sensor.high > hi:
        out["max"] = hi
    return out


_HEADER = re.compile(r"^\s*\[([^\]]+)\]")


def rewrite(text, changes):
    """The profile's text with ``changes`` ({"inputs.force": {"offset":
    -0.01}}) set: a key's line replaced in its table (its comment kept), or
    added after the table's header."""
    lines = text.splitlines()
    for table, values in changes.items():
        start = next((i for i, line in enumerate(lines)
                      if (m := _HEADER.match(line)) and m.group(1).strip() == table), None)
        if start is None:
            raise InvalidSetting(f"the profile has no [{table}] to calibrate")
        end = next((i for i in range(start + 1, len(lines)) if _HEADER.match(lines[i])),
                   len(lines))
        for key, value in values.items():
            new = f"{key} = {value + 0.0:.9g}"  # + 0.0: never "-0"
            pattern = re.compile(rf"^(\s*){re.escape(key)}\s*=\s*[^#]*?(\s*#.*)?$")
            for i in range(start + 1, end):
                m = pattern.match(lines[i])
                if m:
                    lines[i] = m.group(1) + new + (m.group(2) or "")
                    break
            else:
                lines.insert(start + 1, new)
                end += 1
    return "\n".join(lines) + "\n"
