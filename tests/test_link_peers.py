"""The link against Modbus implementations this project did not write (issue
35): pymodbus's own server and datastore as the device under test for the
driver, in both framings and over the three transports, one of its replies
held past the timeout by the line between them; and the driver's register
types, echo and offsets on such a server."""
import contextlib
import os
import re
import struct
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli
from line_helpers import HoldingProxy, PtyLinePair

RIG = os.path.join(ROOT, "devices", "generic_aio_rig.toml")
HEIGHT_M, FORCE_N = 4000 * 2.5e-6, 1000 * 1e-3  # the server's height and force registers


@contextlib.contextmanager
def pymodbus_server(framing, port, *extra):
    """tests/pymodbus_rig.py in its own process; yields the port it serves."""
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "tests", "pymodbus_rig.py"),
                             "--framing", framing, "--port", port, *map(str, extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        assert line, proc.stderr.read()
        yield line
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


@contextlib.contextmanager
def held_link(transport, hold_at=None, hold_s=0.0, extra=(), drop_at=None):
    """A pymodbus server behind a line that holds its ``hold_at``-th reply
    for ``hold_s`` (or loses its ``drop_at``-th); yields the port the client
    opens."""
    if transport == "pty":
        pair = PtyLinePair(hold_at, hold_s, drop_at)
        try:
            with pymodbus_server("rtu", pair.server_path, *extra):
                yield pair.client_path
        finally:
            pair.close()
        return
    with pymodbus_server(transport, "127.0.0.1:0", *extra) as url:
        host, _, number = url.split("://")[1].rpartition(":")
        proxy = HoldingProxy((host, int(number)), f"{transport}://", hold_at, hold_s, drop_at)
        try:
            yield proxy.url
        finally:
            proxy.close()


# (reply held, for how long): none; the identity read's, past the timeout;
# a write's echo; a tick's read, past every retry (the stream must stop)
HOLDS = [(None, 0.0), (1, 0.08), (4, 0.12), (7, 0.3)]


@pytest.mark.parametrize("transport", ["pty", "socket", "tcp"])
@pytest.mark.parametrize("hold_at, hold_s", HOLDS)
def test_a_held_reply_is_never_taken_for_another(transport, hold_at, hold_s, tmp_path):
    """The stream on the rig profile, its default 50 ms timeout and 2
    retries, against pymodbus's server whose height and force registers
    hold 10 mm and 1 N and whose monitor follows the output. Every logged
    height and force is the server's value for that register, every
    read-back a value the output was written: the stream recovers (exit 0,
    the late replies counted and discarded) or vents and exits 1 naming
    what it lacked. Before the fix a held reply shifted every later one by
    a request (the force read 4 N, the height's counts)."""
    log = tmp_path / "run.parquet"
    with held_link(transport, hold_at, hold_s) as port:
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--force-n", 1, "--duration-s", 1, "--rate-hz", 20, "--log", log,
                      timeout=60)
    frame = pd.read_parquet(log)
    assert np.allclose(frame.height_m, HEIGHT_M, rtol=0, atol=1e-12), frame.height_m.unique()
    assert np.allclose(frame.force_n, FORCE_N, rtol=0, atol=1e-12), frame.force_n.unique()
    written = set(frame.pressure_setpoint_pa) | {0.0}
    assert set(frame.pressure_readback_pa) <= written, set(frame.pressure_readback_pa) - written
    if hold_s > 3 * 0.05:  # longer than the three tries
        assert out.returncode == 1, out.stdout + out.stderr
        assert "no reply from unit 1" in out.stderr and "vented the regulator" in out.stderr
        assert "Traceback" not in out.stderr
        return
    assert out.returncode == 0, out.stdout + out.stderr
    assert len(frame) > 0 and "streamed" in out.stdout
    if hold_at is not None:
        assert "late repl" in out.stdout, out.stdout  # the held reply came, and was counted


def write_profile(path, raw):
    """A profile dict as TOML (tables and one level of sub-tables)."""
    def value(v):
        return f'"{v}"' if isinstance(v, str) else ("true" if v is True else
                                                     "false" if v is False else repr(v))
    lines = []
    for section, keys in raw.items():
        subs = {k: v for k, v in keys.items() if isinstance(v, dict)}
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in keys.items() if k not in subs]
        for name, sub in subs.items():
            lines.append(f"[{section}.{name}]")
            lines += [f"{k} = {value(v)}" for k, v in sub.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def rig_profile(**changes):
    """The shipped rig profile as a dict, with ``section__key`` (or
    ``inputs__sensor__key``) changes."""
    import tomllib
    with open(RIG, "rb") as fh:
        raw = tomllib.load(fh)
    for dotted, v in changes.items():
        *where, key = dotted.split("__")
        table = raw
        for name in where:
            table = table.setdefault(name, {})
        table[key] = v
    return raw


@pytest.mark.parametrize("transport", ["pty", "socket"])
@pytest.mark.parametrize("hold_at", [2, 3])
def test_reads_that_look_alike_are_not_mixed_up(transport, hold_at, tmp_path):
    """The monitor, the height and the force in three single-register reads
    (registers 0, 3 and 5): on an RTU line their replies look the same, so
    a reply held past the timeout is listened out before the next read goes,
    and the height never reads the force's counts nor the force the
    height's."""
    profile = write_profile(tmp_path / "apart.toml", rig_profile(
        inputs__height__register=3, inputs__force__register=5))
    log = tmp_path / "run.parquet"
    with held_link(transport, hold_at, 0.08, extra=APART) as port:
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--device-profile", profile, "--force-n", 1, "--duration-s", 1,
                      "--rate-hz", 10, "--log", log, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    frame = pd.read_parquet(log)
    assert np.allclose(frame.height_m, HEIGHT_M, rtol=0, atol=1e-12), frame.height_m.unique()
    assert np.allclose(frame.force_n, FORCE_N, rtol=0, atol=1e-12), frame.force_n.unique()
    assert "late repl" in out.stdout, out.stdout


APART = ["--input", "1=0", "--input", "2=0", "--input", "3=4000", "--input", "5=1000"]


def test_a_lost_reply_costs_a_retry_not_every_request_after(tmp_path):
    """The three reads that look alike, and one reply lost on the line: the
    retry's reply passes for the lost one's, so the retry waits on, and the
    next read's reply passes for it (discarded; that read is tried again).
    The write's echo, which looks like no read's, then clears every older
    wait: were it not so, every read after would wait out a timeout, and every
    tick of the stream's last second would be late. At least 8 of its 11 are sent
    on time (in full suites on a busy machine, 2026-12-25, one tick there was late,
    and once the two after it skipped: a stall of 0.3 s), and every value is the
    right register's."""
    profile = write_profile(tmp_path / "apart.toml", rig_profile(
        inputs__height__register=3, inputs__force__register=5))
    log = tmp_path / "run.parquet"
    with held_link("socket", drop_at=3, extra=APART) as port:
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--device-profile", profile, "--force-n", 1, "--duration-s", 2,
                      "--rate-hz", 10, "--log", log, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    frame = pd.read_parquet(log)
    assert np.allclose(frame.height_m, HEIGHT_M, rtol=0, atol=1e-12), frame.height_m.unique()
    assert np.allclose(frame.force_n, FORCE_N, rtol=0, atol=1e-12), frame.force_n.unique()
    last_second = frame[frame.t_s >= 1.0 - 1e-9]
    on_time = int((~last_second.late).sum())  # (of the ticks at 1.0, 1.1, ... 2.0)
    assert on_time >= 8, frame[["t_s", "late"]].to_string()


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_register_types_and_word_orders_read_as_written(transport, tmp_path):
    """An int16 load cell at -2 counts (65534 on the wire) reads -2 mN, not
    65.534 N; 32-bit height readings in both word orders, and a float32,
    read as the test encoded them (with struct, not the driver's code)."""
    from controller.link.modbus_driver import ModbusDriver
    from controller.link.register_map import load_profile
    cases = [("uint32", "big", 123456, ">I", 2.5e-8), ("int32", "little", 40000, ">i", 2.5e-7),
             ("float32", "little", 0.0125, ">f", 1.0)]
    for kind, order, raw, code, scale in cases:
        high, low = struct.unpack(">HH", struct.pack(code, raw))
        words = (high, low) if order == "big" else (low, high)
        profile = write_profile(tmp_path / f"{kind}.toml", rig_profile(
            inputs__force__type="int16", inputs__force__min=-0.1,
            inputs__height__type=kind, inputs__height__word_order=order,
            inputs__height__register=3, inputs__height__scale=scale))
        with held_link(transport, extra=["--input", "2=65534", "--input", f"3={words[0]}",
                                         "--input", f"4={words[1]}"]) as port:
            driver = ModbusDriver(port, load_profile(profile), timeout_s=0.5)
            try:
                read = driver.read_sensors()
            finally:
                driver.close()
        assert read["force"] == pytest.approx(-2e-3, abs=1e-15), read
        assert read["height"] == pytest.approx(raw * scale, rel=1e-7), (kind, read)


def test_a_busy_reply_does_not_stop_a_stream(tmp_path):
    """Exception 6 (device busy) on the fifth request: sent again within the
    tick, and the stream runs to its end."""
    log = tmp_path / "run.parquet"
    with held_link("tcp", extra=["--busy-at", 5]) as port:
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--force-n", 1, "--duration-s", 0.5, "--rate-hz", 20, "--log", log)
    assert out.returncode == 0, out.stdout + out.stderr
    # to its end: all 11 ticks logged or skipped after a hiccup of a loaded machine (not a
    # count of what a busy machine managed)
    frame = pd.read_parquet(log)
    skipped = re.search(r"(\d+) skipped", out.stdout)
    assert len(frame) + (int(skipped.group(1)) if skipped else 0) == 11, out.stdout
