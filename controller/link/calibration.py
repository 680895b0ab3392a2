"""Calibrating a rig's sensors from its own readings (issue 27, item 5).

With the plate resting and the regulator vented (read back as vented):

- the force sensor's zero (a tare): the offset that makes the mean reading 0 N;
- its span from one known mass on the load cell: the scale that makes the
  mean reading, less the zero, m g (standard gravity; the zero is the
  profile's, so tare first), where the mass moves the reading well clear of
  its noise and the scale stays within a factor of the datasheet's;
- the height sensor's offset from one known height: the offset that makes
  the mean reading that height (its scale is the sensor's datasheet's).

Every figure is the mean of a number of reads; a read at the register's
rail, or reads all of one count, are a sensor fault (a live analogue input
shows noise). The result is a copy of the profile's text with those keys
changed, every comment kept, checked by parsing it again.
"""
import math
import re
import statistics

from ..errors import InvalidSetting, SensorFault

from membrane.constants import GRAVITY as G_STANDARD  # 9.80665 m/s^2: the package's one g
READS = 20  # reads averaged per figure: the counts' noise falls by sqrt(READS)
# Assumed: a span is measured only where the mass moves the reading by at
# least this many times the reads' own standard deviation (and by more than
# SPAN_MIN_COUNTS): below that, the scale is the noise's, not the mass's.
SPAN_NOISE_MULTIPLE = 20.0
SPAN_MIN_COUNTS = 10.0
# Assumed: a datasheet's scale is right to within this factor; a span that
# would change it by more was measured from a wrong zero (a cell never tared,
# or tared with the mass on) or with the mass off the cell.
SPAN_FACTOR_MAX = 3.0


def read_counts(driver, sensor, reads=READS):
    """(mean, standard deviation) of ``reads`` reads of a sensor's register.

    In counts (the profile's scale and offset are what is being set).

    Raises
    ------
    SensorFault
        A read at the register's rail (a broken wire, an input past its
        range), or every read the same count (an analogue input shows noise;
        a frozen or unconnected one does not), naming the sensor.
    """
    counts = [driver.read_sensor_counts(sensor) for _ in range(int(reads))]
    lo, hi = sensor.raw_range
    # the rails: the register's top, and its bottom where that is not 0 (a
    # unipolar input at 0 V reads 0, its noise clipped there: a sensor at
    # rest, not a broken wire; one that reads nothing else has no noise)
    rails = (hi,) if lo == 0 else (lo, hi)
    rail = next((c for c in counts if c in rails), None)
    if rail is not None:
        raise SensorFault(f"{sensor.name} sensor: reads {rail:g}, the rail of its register "
                          f"({sensor.kind}): a broken wire or an input past its range; a "
                          "rail cannot be calibrated")
    sd = statistics.stdev(counts) if len(counts) > 1 else 0.0
    if sd == 0.0:
        raise SensorFault(f"{sensor.name} sensor: reads {counts[0]:g} on every one of "
                          f"{len(counts)} reads: a live analogue input shows a count or more "
                          "of noise; a frozen or unconnected one cannot be calibrated")
    return statistics.fmean(counts), sd


def tare(sensor, mean_counts):
    """Give the profile changes that tare the force sensor at ``mean_counts``.

    {"offset": N, "tared_counts": counts}: the force sensor reads 0 at ``mean_counts`` (kept in
    the profile, for the messages after it).
    """
    return {"offset": -sensor.scale * mean_counts, "tared_counts": mean_counts}


def span(sensor, mean_counts, mass_kg: float, sd_counts: float = 0.0):
    """{"scale": N per count, "offset": N}: ``mass_kg`` on the load cell reads its weight.

    The zero (the counts of the profile's 0 N) kept at 0 N.

    Raises
    ------
    SensorFault
        The mass moves the reading by less than SPAN_NOISE_MULTIPLE times
        the reads' standard deviation ``sd_counts`` (or SPAN_MIN_COUNTS), the
        reading falls with the mass on, or the new scale is more than
        SPAN_FACTOR_MAX from the profile's: each named, with its reason.
    """
    zero = -sensor.offset / sensor.scale
    if not (math.isfinite(mass_kg) and mass_kg > 0.0):
        raise InvalidSetting(f"mass {mass_kg!r} kg: must be finite and > 0")
    change = mean_counts - zero
    needed = max(SPAN_NOISE_MULTIPLE * sd_counts, SPAN_MIN_COUNTS)
    if abs(change) < needed:
        raise SensorFault(f"force sensor: the mass moves the reading {abs(change):.1f} counts "
                          f"from its zero ({zero:.1f}), less than {needed:.1f} "
                          f"({SPAN_NOISE_MULTIPLE:g} times the reads' noise, sd "
                          f"{sd_counts:.2f}): the scale would be the noise's (is the mass on "
                          "the load cell? was it tared with the mass on?)")
    scale = mass_kg * G_STANDARD / change
    if scale * sensor.scale <= 0.0:
        raise SensorFault(f"force sensor: the reading moves {change:.1f} counts the other way "
                          "with the mass on (a load cell wired in reverse, or pressed from "
                          "below): a span needs the mass to raise the force read")
    factor = abs(scale / sensor.scale)
    if not 1.0 / SPAN_FACTOR_MAX <= factor <= SPAN_FACTOR_MAX:
        raise SensorFault(f"force sensor: the span would change the scale {factor:.3g}x (to "
                          f"{scale:.4g} N per count from {sensor.scale:.4g}), more than the "
                          f"{SPAN_FACTOR_MAX:g}x a datasheet's scale is off by: its zero is "
                          "wrong (calibrate --tare first, the load cell bare) or the mass "
                          "is not on it")
    return {"scale": scale, "offset": -scale * zero}


def height_offset(sensor, mean_counts, height_m: float):
    """{"offset": m}: the height sensor reads ``height_m`` at ``mean_counts``."""
    if not (math.isfinite(height_m) and height_m >= 0.0):
        raise InvalidSetting(f"height {height_m!r} m: must be finite and >= 0")
    return {"offset": height_m - sensor.scale * mean_counts}


def within_register(sensor, values):
    """Give ``values`` with the sensor's range narrowed to what the register can show.

    ``values`` with the sensor's range narrowed, where a new scale or offset puts an end of it
    past what the register can show (a sensor whose 0 V now reads 0.01 mm cannot show 0 mm):
    ``min``/``max`` added.
    """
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


def rewrite(text: str, changes):
    """Return the profile's text with ``changes`` set, comments kept.

    Return the profile's text with ``changes`` ({"inputs.force": {"offset": -0.01}}) set: a
    key's line replaced in its table (its comment kept), or added after the table's header.
    """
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
