"""Time to first result: what a new install says while it compiles
(benchmarks/startup.py measures how long). The command line's notices on an
empty cache are checked from the installed wheel (tests/test_wheel.py)."""
import pytest

from conftest import JIT_DISABLED


@pytest.mark.slow
@pytest.mark.skipif(JIT_DISABLED, reason="compiles: JIT run only")
def test_the_python_api_says_when_a_mode_compiles(tmp_path):
    """In Python, through logging (shown with no logging set up), the first
    time a mode compiles; nothing the second time; nothing when its logger
    is silenced (which here compiles the solver). A solve the surface's
    Newton settles leaves the bracketed search uncompiled: a state off the
    surface (60 kPa) compiles it then, saying so once. A state's largest
    stretch and profile compile nothing (their edge, disc and tensions run
    as Python: kernels/as_python.py); nor does a one-off solve compile the
    surface's Newton around its shot (cold_start.PYTHON_NEWTONS)."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    code = ("import logging, sys\n"
            "from membrane import Membrane\n"
            "if sys.argv[1] == 'quiet':\n"
            "    logging.getLogger('membrane.compile').setLevel(logging.ERROR)\n"
            "m = Membrane()\n"
            "if sys.argv[2] == 'pressure_for':\n"
            "    eq = m.pressure_for(0.010, 1.0, warn=False)\n"
            "    eq.largest_stretch(), eq.profile()\n"
            "else:\n"
            "    m.solve(5e3, 1.0, warn=False)\n"
            "    from membrane.kernels import cold_start as C, shot\n"
            "    print(len(C.newton_from_surface.signatures), len(shot.shoot_to.signatures))\n"
            "if sys.argv[2] == 'off the surface':\n"
            "    m.solve(60e3, 1.0, warn=False)\n")

    def python(*args):
        proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                              text=True, env=env, timeout=600)
        assert proc.returncode == 0, proc.stderr
        python.stdout = proc.stdout
        return proc.stderr
    assert python("quiet", "solve") == ""
    assert python.stdout.split() == ["0", "1"]  # the shot compiled, the Newton not
    said = python("say", "pressure_for").strip().splitlines()
    assert said == ["compiling the inverse solve for this processor, once: about 3 s "
                    "(mooney-rivlin, frictionless; numba's cache keeps it)"]
    assert python("say", "pressure_for") == ""
    said = python("say", "off the surface").strip().splitlines()
    assert said == ["compiling the bracketed search for this processor, once: about 4 s "
                    "(mooney-rivlin, frictionless; numba's cache keeps it)"]
    assert python("say", "off the surface") == ""


def test_one_stamp_for_every_kernel_cache(tmp_path, monkeypatch):
    """A cache made for other kernel sources is removed before any kernel is
    loaded from it (a stale caller of the integrator's C functions would
    crash); one made for these sources is kept."""
    import types

    from membrane.kernels import cache
    kernel = types.SimpleNamespace(_cache=types.SimpleNamespace(_cache_path=str(tmp_path)))
    stale = [tmp_path / "shooting.shoot-1.py311.nbi", tmp_path / "shooting.shoot-1.py311.1.nbc"]
    for path in stale:
        path.write_bytes(b"old")
    (tmp_path / cache.MARKER).write_text("a hash of other sources\n")
    monkeypatch.setattr(cache, "_CHECKED", [])
    cache.check_once(kernel)
    assert not any(p.exists() for p in stale)
    assert (tmp_path / cache.MARKER).read_text().strip() == cache.sources_hash()
    stale[0].write_bytes(b"new")
    monkeypatch.setattr(cache, "_CHECKED", [])
    cache.check_once(kernel)  # the stamp agrees: the cache stays
    assert stale[0].exists()


@pytest.mark.slow
@pytest.mark.skipif(JIT_DISABLED, reason="compiles: JIT run only")
def test_the_rig_simulator_compiles_before_it_serves(tmp_path):
    """On an empty numba cache, regulator-sim --rig says it compiles and
    prints its port only once the membrane model is compiled: the first
    setpoint and the force read after it answer within a 0.2 s timeout
    (they took about 20 s, every client timing out, before issue 35), and so
    do a low setpoint's and its read, the sheet below the plate."""
    import os
    import subprocess
    import sys
    import time

    from cli_helpers import ROOT
    from controller.link.modbus_driver import ModbusDriver
    scene = tmp_path / "still.toml"
    scene.write_text('[run]\nname = "still"\ntrials = 1\n[trajectory]\nh_start_mm = 6.0\n'
                     'h_turn_mm = 12.0\ntrial_s = 4.0\n[targets]\nforce_n = [1.0]\n')
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    sim = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                            "--protocol", "modbus", "--ideal", "--rig", str(scene)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        port = sim.stdout.readline().strip()
        assert port, sim.stderr.read()
        driver = ModbusDriver(port, os.path.join(ROOT, "devices", "generic_aio_rig.toml"),
                              timeout_s=0.2, retries=0)
        try:
            t0 = time.perf_counter()
            driver.set_pressure(8000.0)
            force = driver.read_sensors()["force"]
            took = time.perf_counter() - t0
            # and a sheet below the plate (a stream's first ticks, the regulator filling):
            # its route compiled before serving too (inside this read, 12 s, it timed out)
            t0 = time.perf_counter()
            driver.set_pressure(100.0)
            low = driver.read_sensors()["force"]
            took_low = time.perf_counter() - t0
            driver.vent()
        finally:
            driver.close()
    finally:
        sim.terminate()
        _, err = sim.communicate(timeout=10)
    assert took < 0.4 and force > 0.1, (took, force)
    assert took_low < 0.4 and low == 0.0, (took_low, low)
    assert "compiling the rig's membrane model" in err, err


@pytest.mark.slow
@pytest.mark.skipif(JIT_DISABLED, reason="compiles: JIT run only")
def test_a_stream_on_a_rig_compiles_its_model_check_before_its_first_tick(tmp_path):
    """On an empty numba cache, stream --sensors compiles (or loads) the table's inverses
    its model check calls every tick before the first tick, not inside it: there, on a
    clean clone's CI, they stalled the stream 11.6 s at its second tick, past the
    watchdog (a fault, exit 1). The simulator keeps the suite's cache; the stream has an
    empty one of its own."""
    from cli_helpers import run_cli
    from sim_helpers import regulator_sim
    scene = tmp_path / "still.toml"
    scene.write_text('[run]\nname = "still"\nrate_hz = 20\ntrials = 1\nsettle_s = 0.5\n'
                     '[trajectory]\nh_start_mm = 6.0\nh_turn_mm = 8.0\ntrial_s = 1.0\n'
                     '[targets]\nforce_n = [1.0]\n')
    with regulator_sim("--protocol", "modbus", "--ideal", "--rig", scene,
                       "--port", "tcp://127.0.0.1:0") as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--scene", scene, "--log", tmp_path / "log.parquet",
                      env={"NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    assert out.returncode == 0, out.stdout + out.stderr
    assert "compiling the controller's interpolant" in out.stderr, out.stderr
