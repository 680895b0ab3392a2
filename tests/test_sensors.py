"""A rig's sensors in the device profile (issue 27, item 1): which of the
module's inputs hold the height sensor and the load cell, their scalings and
ranges, checked as the outputs are; and read over the wire."""
import pytest

from controller.errors import InvalidSetting, SensorFault
from controller.link.register_map import load_profile, parse_profile
from membrane_actuator.data_paths import find
from sim_helpers import regulator_sim

RIG = find("generic_aio_rig", "devices")


def _raw(**changes):
    import tomllib
    with open(RIG, "rb") as fh:
        raw = tomllib.load(fh)
    for dotted, value in changes.items():
        sensor, key = dotted.split("__")
        if value is None:
            del raw["inputs"][sensor][key]
        else:
            raw["inputs"][sensor][key] = value
    return raw


def test_the_shipped_rig_profile_names_both_sensors():
    profile = load_profile(RIG)
    height, force = profile.sensor("height"), profile.sensor("force")
    assert (height.unit, height.register, force.unit, force.register) == ("m", 1, "N", 2)
    # 10 V at full scale is 10000 counts: 25 mm and 10 N, as the file says
    assert height.value(10000) == pytest.approx(0.025) and force.value(10000) == pytest.approx(10)
    assert height.counts(0.0125) == 5000 and force.counts(height.value(0)) == 0
    assert load_profile(find("generic_ao", "devices")).sensors == ()


@pytest.mark.parametrize("changes, needle", [
    ({"height__register": 0}, "inputs.height.register = 0: already the regulator's monitor's"),
    ({"force__register": 1}, "inputs.force.register = 1: already the height sensor's"),
    ({"height__scale": 0.0}, "inputs.height.scale = 0"),
    ({"force__min": 20.0}, "min = 20.0 N is not below max = 10.0 N"),
    ({"force__max": 100.0}, "lies outside what the register can show (0 to 65.535 N"),
    ({"height__function": 5}, "inputs.height.function = 5: 3 (holding) or 4"),
    ({"height__register": 70000}, "inputs.height.register = 70000: 0 to 65535"),
    ({"force__scale": None}, "inputs.force.scale is required"),
    ({"force__offset": float("nan")}, "inputs.force.offset = nan: must be a finite number"),
])
def test_a_bad_sensor_entry_is_refused_naming_it(changes, needle):
    with pytest.raises(InvalidSetting, match=None) as caught:
        parse_profile(_raw(**changes), "rig.toml")
    assert needle in str(caught.value), str(caught.value)


def test_an_unknown_sensor_is_refused():
    raw = _raw()
    raw["inputs"]["pressure"] = dict(raw["inputs"]["force"], register=5)
    with pytest.raises(InvalidSetting, match="inputs.pressure: unknown sensor; known: height"):
        parse_profile(raw, "rig.toml")


def test_the_sensors_read_over_the_wire():
    """Against the simulated module (no rig behind it yet: its spare inputs
    read 0 V): both sensors read their 0 V values; a profile whose range
    excludes that reading is a sensor fault, named."""
    from controller.link.modbus_driver import ModbusDriver
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                       "--device-profile", RIG) as (port, _):
        driver = ModbusDriver(port, RIG)
        try:
            assert driver.read_sensors() == {"height": 0.0, "force": 0.0}
        finally:
            driver.close()
        narrow = parse_profile(_raw(force__offset=-1.0, force__min=0.0), RIG)
        driver = ModbusDriver(port, narrow)
        try:
            with pytest.raises(SensorFault, match="force sensor: reads -1 N, outside its range 0"):
                driver.read_sensors()
        finally:
            driver.close()


SHORT_RIG = """[run]
name = "rig"
rate_hz = 20
trials = 1
settle_s = 0
[trajectory]
h_start_mm = 6.0
h_turn_mm = 12.0
trial_s = 4.0
[targets]
force_n = [1.0]
"""


def test_the_rig_simulator_serves_the_stage_and_the_membranes_force(tmp_path):
    """regulator-sim --rig SCENE (issue 27, item 2): before the first setpoint
    the stage holds the trajectory's start; from it the plate rises towards
    the turning height; the force read is the membrane model's at the
    pressure read back and the height read (Membrane.force_for), to the
    sensors' quantisation (1e-3 N of force; 2.5 um of height) and the
    plate's travel between the two reads (at most 3 mm/s here, times the
    time the reads took, times the model's dF/dh there)."""
    import time

    from controller.link.modbus_driver import ModbusDriver
    from membrane import Membrane
    scene = tmp_path / "rig.toml"
    scene.write_text(SHORT_RIG)
    # over a pseudo-terminal: a socket's free port, found then bound, can be
    # taken in between by another test's simulator
    with regulator_sim("--protocol", "modbus", "--ideal", "--rig", scene) as (port, _):
        # a generous timeout: RTU replies carry no transaction id, so a reply
        # that comes after a retry's request (a loaded machine) would be taken
        # for the next read's
        driver = ModbusDriver(port, RIG, timeout_s=0.5)
        try:
            assert driver.read_sensors()["height"] == pytest.approx(0.006, abs=3e-6)
            m, heights = Membrane(), []
            for _ in range(8):
                p = driver.set_pressure(8000.0)
                t0 = time.perf_counter()
                read = driver.read_sensors()
                took = time.perf_counter() - t0
                heights.append(read["height"])
                h = read["height"]
                force = m.force_for(h, p).force
                slope = abs(m.force_for(h + 1e-5, p).force - force) / 1e-5
                travel = 3e-3 * took + 2.5e-6
                assert read["force"] == pytest.approx(force, abs=1e-3 + slope * travel), \
                    (read, p, took)
                time.sleep(0.15)
        finally:
            driver.vent()
            driver.close()
    assert heights == sorted(heights) and 0.006 < heights[-1] < 0.012, heights


@pytest.mark.parametrize("args, needle", [
    (["--protocol", "ascii", "--rig", "exp2_ideal"],
     "--rig: the rig's sensors are on a Modbus module"),
    (["--protocol", "modbus", "--rig", "exp2_ideal", "--device-profile", "generic_ao"],
     "a rig needs [inputs.height]"),
    (["--protocol", "modbus", "--rig", "no_such_scene"], "--rig"),
])
def test_a_rig_without_what_it_needs_is_refused(args, needle):
    from cli_helpers import run_cli
    out = run_cli("regulator-sim", *args, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert needle in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr


# ------------------------------------------------------------- register types (issue 35)
@pytest.mark.parametrize("changes, needle", [
    ({"force__type": "int64"}, "inputs.force.type = 'int64': one of 'uint16', 'int16'"),
    ({"force__word_order": "little"}, "inputs.force.word_order: only a 32-bit type"),
    ({"height__type": "uint32"},  # registers 1 and 2: the force's is 2
     "inputs.force.register = 2: already the height sensor's"),
    ({"force__type": "float32", "force__register": 0},
     "inputs.force.register = 0: already the regulator's monitor's"),
    ({"force__type": "int32", "force__register": 65535},
     "inputs.force.register = 65535: 0 to 65534 (int32 takes two registers)"),
    ({"height__type": "float32", "height__word_order": "middle"},
     "inputs.height.word_order = 'middle': one of 'big', 'little'"),
])
def test_a_register_type_is_checked(changes, needle):
    with pytest.raises(InvalidSetting) as caught:
        parse_profile(_raw(**changes), "rig.toml")
    assert needle in str(caught.value), str(caught.value)


@pytest.mark.nojit
def test_register_types_decode_as_struct_does():
    """Each type's decoding against struct on the same bytes (big-endian
    registers, the word order between them), and encode its inverse."""
    import struct

    from controller.link.sensors import TYPES
    base = parse_profile(_raw(height__register=5), "rig.toml").sensor("height")
    import dataclasses
    for kind, value in (("uint16", 65534), ("int16", -2), ("uint32", 3_000_000_000),
                        ("int32", -123456789), ("float32", -1.5e-3)):
        for order in ("big", "little"):
            s = dataclasses.replace(base, kind=kind, word_order=order)
            code = {"uint16": ">H", "int16": ">h", "uint32": ">I", "int32": ">i",
                    "float32": ">f"}[kind]
            data = struct.pack(code, value)
            words = list(struct.unpack(f">{len(data) // 2}H", data))
            if order == "little":
                words.reverse()
            assert s.decode(words) == pytest.approx(value, rel=1e-7)
            assert list(s.encode(s.decode(words))) == words
            assert s.width == TYPES[kind][2]
