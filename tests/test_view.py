"""The live view (stream --view) and the one-page report (replay --html, sweep --html), issue 42.

The pages are loaded in a real headless Chromium (Debian's chromium and chromium-driver,
driven by Selenium), against a real stream on the simulated rig; the server's doors and
its token are checked with plain HTTP requests. Where no browser can be installed the
browser tests skip, saying why. With MEMBRANE_SCREENSHOTS=DIR the tests save what the
browser showed there (docs/images/ holds the ones the docs show).
"""
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest

from cli_helpers import ROOT, run_cli
from sim_helpers import DEVICE_SIDE, device_events, regulator_sim, vented_by_the_controller

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
SCENE = "exp2_closed_loop_short"


# ------------------------------------------------------------------ the browser
@pytest.fixture(scope="module")
def browser():
    """A headless Chromium driven by Selenium (skips, saying why, where there is none)."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (the test extra has it)")
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    if missing:
        pytest.skip(f"no browser: {', '.join(missing)} missing (.ci/run installs Debian's "
                    "chromium and chromium-driver; apt-get install chromium chromium-driver)")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    # headless, and no connection of Chromium's own: this machine's network is closed
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1400,1100"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()


def _screenshot(browser, name):
    folder = os.environ.get("MEMBRANE_SCREENSHOTS")
    if folder:
        os.makedirs(folder, exist_ok=True)
        browser.save_screenshot(os.path.join(folder, name))


def _wait(what, timeout_s=60.0, every=0.1, why=None):
    """Return what() once it is truthy; on timeout fail saying why() (what the page and the
    stream showed), not only that the time ran out."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = what()
        if got:
            return got
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout_s} s" + (f": {why()}" if why else ""))


# ------------------------------------------------------------------ a stream with a view
class Stream:
    """`cli.py stream ... --view ADDRESS` as its own process; its URL from its stderr."""

    def __init__(self, *args, env=None):
        self.proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                                      *map(str, args)], cwd=ROOT, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err: list[str] = []
        self.out = ""
        threading.Thread(target=self._read_err, daemon=True).start()

    def _read_err(self):
        for line in self.proc.stderr:
            self.err.append(line)

    def url(self):
        found = _wait(lambda: next((m for line in self.err for m in
                                    re.findall(r"live view: (http://\S+)", line)), None)
                      or self.proc.poll() is not None)
        assert isinstance(found, str), "".join(self.err)
        return found

    def wait(self, timeout_s=60):
        self.out = self.proc.stdout.read()
        self.proc.wait(timeout=timeout_s)
        return self.proc.returncode

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def _what_was_shown(browser, stream):
    """The page's state line and the stream's stderr so far (for a timeout's message)."""
    try:
        state = browser.find_element("id", "state").text
    except Exception as exc:  # noqa: BLE001 (a message, whatever the page did)
        state = f"(no state line: {exc})"
    return (f"page state {state!r}; stream running: {stream.proc.poll() is None}; "
            f"its stderr: {''.join(stream.err)!r}")


def _http(url, method="GET"):
    """(status, body) of one request (the events: the first event only)."""
    request = urllib.request.Request(url, method=method)
    try:
        with urllib.request.urlopen(request, timeout=10) as reply:
            if reply.headers.get("Content-Type") == "text/event-stream":
                return reply.status, reply.readline().decode()
            return reply.status, reply.read().decode()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode()


def _sim(state):
    return regulator_sim("--protocol", "modbus", "--rig", SCENE, "--port", "tcp://127.0.0.1:0",
                         "--state-log", state, *DEVICE_SIDE)


def test_the_live_page_follows_a_stream_and_vents_it(browser, tmp_path):
    """The issue's browser test: the page, served off loopback, needs its token (403
    without it, every door); in Chromium it shows the stream's values changing between two
    reads; "vent now" ends the stream as Ctrl-C does (exit 130, the regulator vented by
    the controller and read back: the simulator's output 0 Pa)."""
    state = tmp_path / "state.jsonl"
    with _sim(state) as (port, sim):
        stream = Stream("--protocol", "modbus", "--port", port, "--sensors", "--scene", SCENE,
                        "--view", "0.0.0.0:0", "--log", tmp_path / "log.parquet")
        try:
            url = stream.url()
            token = re.search(r"\?token=([\w.~-]+)$", url).group(1)
            base = url.split("?")[0].replace("0.0.0.0", "127.0.0.1")
            # without the token, or with another, every door is shut
            for door, method in (("", "GET"), ("events", "GET"), ("vent", "POST")):
                for query in ("", "?token=wrong-token"):
                    code, body = _http(base + door + query, method)
                    assert code == 403 and "token" in body, (door, query, code)
            # with it: the page and nothing else; no way to set anything
            assert _http(f"{base}nothing?token={token}")[0] == 404
            assert _http(f"{base}?token={token}", "PUT")[0] == 405
            assert _http(f"{base}setpoint?token={token}", "POST")[0] == 404
            browser.get(f"{base}?token={token}")
            # the first tick's time once the stream runs (the page may open while it loads
            # its table and compiles), then another read 0.6 s later
            first = _wait(lambda: _seconds(browser.find_element("id", "status-t").text) > 0
                          and browser.find_element("id", "status-t").text,
                          why=lambda: _what_was_shown(browser, stream))
            time.sleep(0.6)
            second = browser.find_element("id", "status-t").text
            assert first != second, (first, second)  # the values move, 5+ times a second
            panel = browser.find_element("id", "channel-regulator")
            assert float(panel.find_element("class name", "readback").text) >= 0.0
            assert float(panel.find_element("class name", "height").text) > 0.0
            time.sleep(1.5)  # the plots a few seconds long, for the docs' picture
            _screenshot(browser, "live-view.png")
            assert sim.poll() is None
            browser.find_element("id", "vent").click()
            assert stream.wait() == 130, "".join(stream.err)
        finally:
            stream.stop()
        errors = "".join(stream.err)
        assert "stopped by the live view's vent now" in errors and "vented the regulator" in \
            errors
        # the last event was sent before the stream exited (LiveView.finish waits until an
        # open page's connection has written it); the page shows it once Chromium has
        # handled it, which may be after the stream's process is gone
        _wait(lambda: "ended:" in browser.find_element("id", "state").text, timeout_s=5,
              why=lambda: browser.find_element("id", "state").text)
        assert "exit 130" in browser.find_element("id", "state").text
        # the simulator's monitor, read by pymodbus's client: 0 Pa once the scene's 0.3 s
        # lag has let the last of the air out (the stream read it below 100 Pa already)
        assert _wait(lambda: _monitor_pa(port) == 0.0, timeout_s=10)
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=10)
    assert vented_by_the_controller(state), device_events(state)


def _seconds(text):
    """The status line's time, '12.34 s' (0 before the first tick, '-' before any event)."""
    found = re.fullmatch(r"(-?[0-9.]+) s", text.strip())
    return float(found.group(1)) if found else 0.0


def _monitor_pa(port):
    """Pa, the simulated module's monitor input as a Modbus client reads it."""
    from pymodbus.client import ModbusTcpClient

    from controller.link.register_map import load_profile
    profile = load_profile("generic_aio_rig")
    host, number = port[len("tcp://"):].rsplit(":", 1)
    client = ModbusTcpClient(host, port=int(number))
    assert client.connect()
    try:
        read = client.read_input_registers if profile.in_function == 4 else \
            client.read_holding_registers
        reply = read(profile.in_register, count=1, device_id=profile.unit_id)
        return profile.pressure_of_input(reply.registers[0])
    finally:
        client.close()


def test_the_live_page_shows_every_channel_of_an_array(browser, tmp_path):
    """stream --array --view: a panel a finger, each with its own measured force and
    height, and the page told the stream ran to its end (exit 0)."""
    gripper = os.path.join(ROOT, "devices", "gripper3_rig.toml")
    grasp = os.path.join(ROOT, "examples", "gripper3_grasp.csv")
    env = dict(os.environ, MEMBRANE_ACTUATOR_DATA=str(tmp_path / "data"))
    with regulator_sim("--array", gripper, "--rig", grasp, "--port", "tcp://127.0.0.1:0") \
            as (port, sim):
        stream = Stream("--port", port, "--array", gripper, "--schedule", grasp, "--sensors",
                        "--mode", "closed-loop", "--view", "127.0.0.1:0", env=env)
        try:
            browser.get(stream.url())
            heights = {}
            for name in ("thumb", "index", "middle"):
                panel = _wait(lambda: browser.find_elements("id", f"channel-{name}"))[0]
                force = _wait(lambda: _number(panel.find_element("class name", "force").text)
                              > 0.0 and panel)
                heights[name] = _number(force.find_element("class name", "height").text)
            assert all(h > 0.0 for h in heights.values()), heights
            assert stream.wait(timeout_s=120) == 0, "".join(stream.err)
        finally:
            stream.stop()
    _wait(lambda: "(exit 0)" in browser.find_element("id", "state").text, timeout_s=5)
    assert "ran to its end" in browser.find_element("id", "state").text


def _number(text):
    """A panel's number ('-' before its first value: 0)."""
    try:
        return float(text)
    except ValueError:
        return 0.0


def test_a_loopback_view_needs_no_token_unless_given_one(tmp_path):
    """A bare --view serves 127.0.0.1 without a token; --view-token sets one there too;
    a bad address or token is refused before anything opens, naming it (exit 2)."""
    with regulator_sim("--protocol", "modbus", "--port", "tcp://127.0.0.1:0") as (port, sim):
        common = ("--protocol", "modbus", "--port", port, "--force-n", 1, "--heights",
                  "exp2_heights")
        stream = Stream(*common, "--view", "127.0.0.1:0")
        try:
            url = stream.url()
            assert "token" not in url
            code, body = _http(url)
            assert code == 200 and "vent now" in body
            code, event = _http(url + "events")
            assert code == 200 and event.startswith("data: ")
            assert _http(url + "vent", "POST")[0] == 202
            assert stream.wait() == 130
        finally:
            stream.stop()
        stream = Stream(*common, "--view", "127.0.0.1:0", "--view-token", "s3cret-token")
        try:
            url = stream.url()
            assert url.endswith("?token=s3cret-token")
            assert _http(url.split("?")[0])[0] == 403 and _http(url)[0] == 200
            assert _http(url.replace("/?", "/vent?"), "POST")[0] == 202
            assert stream.wait() == 130
        finally:
            stream.stop()
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=10)
    for args, needle in ((("--view", "127.0.0.1:99999"), "port 99999 is outside 0-65535"),
                         (("--view", "here"), "--view 'here': [HOST:]PORT"),
                         (("--view-token", "abcdefgh"), "--view-token is for the live view"),
                         (("--view", "--view-token", "a b"), "--view-token 'a b'")):
        out = run_cli("stream", "--port", "/dev/null", "--force-n", 1, "--heights",
                      "exp2_heights", *args)
        assert out.returncode == 2 and needle in out.stderr and "Traceback" not in out.stderr


# ------------------------------------------------------------------ the server in process
class _World:
    """A stream's log as the view reads it (StreamWorld's view_rows), made up."""

    def __init__(self, n, duration):
        from controller.link.stream import StreamWorld
        self.rows = {"t_s": [k * duration / (n - 1) for k in range(n)],
                     "height_m": [0.005] * n, "force_target_n": [1.0] * n,
                     "pressure_setpoint_pa": [5e3] * n, "pressure_readback_pa": [4.9e3] * n}
        self.n, self.late, self.duration = n, 2, duration
        self.view_rows = lambda a, b: StreamWorld.view_rows(self, a, b)


def test_the_events_carry_the_log_as_it_grows():
    """What a page is sent: the new rows only, at most MAX_POINTS a push (the last kept),
    a late joiner the plots' window, a force the stream does not log as null (never NaN,
    which JSON cannot carry)."""
    from membrane_actuator.view.server import MAX_POINTS, WINDOW_S, LiveView
    view = LiveView("127.0.0.1", 0)
    try:
        assert view.token is None
        event, cursor = view.event(0)
        assert event["n"] == 0 and event["rows"] is None and cursor == 0
        world = _World(3001, 30.0)  # 100 Hz, 30 s
        view.attach(world, 3001)
        world.n = 2000
        event, cursor = view.event(0)
        rows = event["rows"]
        assert cursor == 2000 and rows["t"][-1] == pytest.approx(19.99)
        assert len(rows["t"]) <= MAX_POINTS + 1
        assert rows["t"][0] >= 19.99 - WINDOW_S - 0.011  # the window, not the whole run
        assert rows["channels"]["regulator"]["force_n"] == [None] * len(rows["t"])
        json.loads(json.dumps(event, allow_nan=False))
        world.n = 2005
        event, cursor = view.event(cursor)
        assert event["rows"]["t"] == pytest.approx([20.0, 20.01, 20.02, 20.03, 20.04])
        assert view.event(cursor)[0]["rows"] is None and event["late"] == 2
        view.ended_with("ran to its end; vented the regulator; 3001 ticks logged")
    finally:
        view.finish(0)
    assert view.ended == {"text": "ran to its end; vented the regulator; 3001 ticks logged",
                          "status": 0}


def test_a_view_off_loopback_makes_its_own_token():
    from membrane_actuator.view.server import LiveView, is_loopback, parse_address
    assert parse_address("") == ("127.0.0.1", 8050) and parse_address("9000") == \
        ("127.0.0.1", 9000) and parse_address("[::1]:8051") == ("::1", 8051)
    assert is_loopback("127.0.0.2") and is_loopback("localhost") and not is_loopback("0.0.0.0")
    view = LiveView("0.0.0.0", 0)
    try:
        assert len(view.token) >= 20 and view.url.endswith(f"?token={view.token}")
    finally:
        view.finish(0)


# ------------------------------------------------------------------ one page of a run
def test_the_replay_page_opens_offline_with_its_figures(browser, tmp_path):
    """replay --html: one file that loads nothing (no http or https address in it), opened
    from disk in Chromium with no server: its three figures drawn, the summary's rows, the
    scene's text and the versions."""
    page = tmp_path / "run.html"
    out = run_cli("replay", "--scene", SCENE, "--out", tmp_path / "run", "--html", page)
    assert out.returncode == 0, out.stderr
    text = page.read_text()
    assert not re.search(r"(src|href)\s*=\s*['\"]?https?:", text)
    assert "<script" not in text
    browser.get(page.as_uri())
    images = browser.find_elements("tag name", "img")
    assert len(images) == 3
    for img in images:
        assert browser.execute_script("return arguments[0].complete && "
                                      "arguments[0].naturalWidth", img) > 300
    rows = browser.find_elements("css selector", "table.summary tbody tr")
    assert len(rows) == 5  # 2 trials x 2 stages, and the target's whole
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    mean = float(rows[-1].find_elements("tag name", "td")[3].text)
    assert mean == pytest.approx(100 * summary["targets"][0]["mean_rel_error"], rel=1e-3)
    body = browser.find_element("tag name", "body").text
    assert 'name = "exp2_closed_loop_short"' in body and "membrane-actuator" in body
    _screenshot(browser, "replay-page.png")
    refused = run_cli("replay", "--scene", SCENE, "--out", tmp_path / "r2", "--html",
                      tmp_path / "run.htm")
    assert refused.returncode == 2 and "--html" in refused.stderr
