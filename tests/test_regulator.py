"""The simulated regulator: its model in-process, and as a real process on a
pseudo-terminal or a socket, opened with pyserial like a real port."""
import math
import time

import numpy as np
import pytest

from controller import K8P, Codec, K8PDriver, RegulatorModel, SerialTransport
from sim_helpers import regulator_sim


def test_profile_states_every_source():
    fields = ("full_scale_pa", "resolution_pa", "response_time_s", "dead_band_pa",
              "hysteresis_pa", "repeatability_pa", "watchdog_s")
    assert set(K8P.sources) == set(fields)
    assert all(K8P.sources[f] for f in fields)


def test_ideal_model_follows_at_once():
    m = RegulatorModel(K8P, effects=())
    assert m.set(5000.0, 0.0) == 5000.0 and m.read(0.001) == 5000.0
    assert m.rng is None  # no effect named: no random numbers at all


def test_lag_is_first_order():
    m = RegulatorModel(K8P, effects=("lag",))
    m.set(10e3, 0.0)
    tau = K8P.response_time_s
    for t in (0.01, 0.03, 0.1):
        assert m.read(t) == pytest.approx(10e3 * (1 - math.exp(-t / tau)), rel=1e-12)


def test_dead_band_and_hysteresis():
    db = RegulatorModel(K8P, effects=("lag", "dead_band"))
    db.set(5000.0, 0.0)
    assert db.read(10.0) == pytest.approx(5000.0 - K8P.dead_band_pa)  # stops at the band
    db.set(5000.0 - 0.5 * K8P.dead_band_pa, 10.0)  # within the band of the output
    assert db.read(20.0) == pytest.approx(5000.0 - K8P.dead_band_pa)  # small change: ignored
    db.set(5200.0, 20.0)  # outside it: corrected up to the band's edge
    assert db.read(30.0) == pytest.approx(5200.0 - K8P.dead_band_pa)
    hy = RegulatorModel(K8P, effects=("hysteresis",))
    half = 0.5 * K8P.hysteresis_pa
    assert hy.set(5000.0, 0) == pytest.approx(5000.0 - half)  # rising: lags by half the play
    assert hy.set(4950.0, 1) == pytest.approx(5000.0 - half)  # inside the play: no change
    assert hy.set(3000.0, 2) == pytest.approx(3000.0 + half)  # falling: leads by half


def test_repeatability_is_seeded_and_only_when_named():
    a = RegulatorModel(K8P, effects=("repeatability",), seed=7)
    b = RegulatorModel(K8P, effects=("repeatability",), seed=7)
    xs = [a.set(5000.0, k) for k in range(200)]
    assert xs == [b.set(5000.0, k) for k in range(200)]
    assert np.std(xs) == pytest.approx(K8P.repeatability_pa, rel=0.2)


def _driver(port, timeout_s=0.2):
    transport = SerialTransport(port)
    return transport, K8PDriver(Codec(transport, timeout_s=timeout_s, retries=2), K8P)


def test_the_regulator_effects_are_the_registrys():
    """One vocabulary: the simulated regulator's effects are the registry's
    stage-"regulator" effects, each acting with the profile field the registry
    names, so a scene's [effects.repeatability] reaches the model's scatter."""
    import dataclasses

    from controller.errors import InvalidSetting
    from controller.plant.effects import EFFECTS
    from controller.replay.assembly import regulator_of
    from controller.replay.scene import parse_scene
    from controller import ALL_EFFECTS
    assert ALL_EFFECTS == tuple(n for n, c in EFFECTS.items() if c.stage == "regulator")
    with pytest.raises(InvalidSetting, match="unknown regulator effects .'supply_noise'."):
        RegulatorModel(K8P, ("lag", "supply_noise"))
    scene = parse_scene('[run]\nname = "r"\n[targets]\nforce_n = [1.0]\n[effects.repeatability]\nsd_pa = 300.0\n')
    profile, names = regulator_of(scene)
    assert names == ("repeatability",) and profile.repeatability_pa == 300.0
    model = RegulatorModel(profile, names, seed=1)
    settled = [model.set(5e3 + (k % 2), 0.01 * k) for k in range(2000)]
    sd = float(np.std(settled))
    assert abs(sd - 300.0) < 300.0 * 4 / math.sqrt(2000), sd  # 4 standard errors of an sd
    off = RegulatorModel(dataclasses.replace(K8P, repeatability_pa=300.0), ("lag",), seed=1)
    assert off.set(5e3, 0.0) == 0.0 and off.read(1.0) == pytest.approx(5e3)


def test_a_real_process_on_a_pseudo_terminal():
    with regulator_sim("--ideal") as (port, proc):
        assert port.startswith("/dev/")
        transport, drv = _driver(port)
        with transport:
            assert drv.identify().startswith("K8P-SIM,100000")
            assert drv.set_pressure(5000.0) == 5000.0
            assert drv.read_pressure() == 5000.0
            drv.vent()
            assert drv.read_pressure() == 0.0


def test_a_real_process_on_a_socket():
    with regulator_sim("--ideal", "--port", "socket://127.0.0.1:0") as (port, proc):
        assert port.startswith("socket://127.0.0.1:")
        transport, drv = _driver(port)
        with transport:
            assert drv.set_pressure(1234.5) == 1234.5


def test_watchdog_vents():
    with regulator_sim("--ideal", "--watchdog-s", 0.2) as (port, proc):
        transport, drv = _driver(port)
        with transport:
            assert drv.set_pressure(8000.0) == 8000.0
            time.sleep(0.5)  # no setpoint for longer than the watchdog
            assert drv.read_pressure() == 0.0


def test_lagged_process_output():
    with regulator_sim("--effects", "lag") as (port, proc):
        transport, drv = _driver(port)
        with transport:
            first = drv.set_pressure(10e3)
            time.sleep(0.15)  # 5 time constants
            later = drv.read_pressure()
            assert first < 0.5 * 10e3 and later > 0.98 * 10e3
