"""A simulated regulator on a port, as its own process.

What the command line's ``regulator-sim`` serves, and the replay's regulator over a pseudo-terminal
(``python -m controller.link.sim SETTINGS_JSON``).

It prints the port as the first line of standard output, then serves until
interrupted (SIGINT or SIGTERM).
"""
from __future__ import annotations

import dataclasses
import importlib
import signal

from ...control.datasheet import K8P
from ...errors import ControllerError, InvalidSetting
from ..protocols import PROTOCOLS, info
from .regulator import ALL_EFFECTS, RegulatorModel


@dataclasses.dataclass(frozen=True)
class SimSettings:
    """What a simulated regulator is.

    Its port ("pty" or socket://HOST:PORT), protocol, the regulator effects it simulates and
    their seed, overrides of the K8P profile's figures, its watchdog (None: the protocol's),
    injected faults (after N requests: garble, stall, exit) and, for modbus, the module's
    register map (a TOML path), unit id and whether its pseudo-terminal line echoes (a 2-wire
    RS-485 adapter); for tests that must tell a controller's vent from the device's own,
    whether a client going away vents it, and a file for its state log (device.py).
    """

    port: str = "pty"
    protocol: str = "ascii"
    effects: tuple = ALL_EFFECTS
    seed: int | list = 0
    watchdog_s: float | None = None
    time_constant_s: float | None = None
    dead_band_pa: float | None = None
    hysteresis_pa: float | None = None
    repeatability_pa: float | None = None
    garble_after: int | None = None
    stall_after: int | None = None
    stuck_after: int | None = None
    exit_after: int | None = None
    device_profile: str | None = None
    unit_id: int | None = None
    line_echo: bool = False
    disconnect_vent: bool = True
    state_log: str | None = None


def regulator_model(settings: SimSettings) -> RegulatorModel:
    """Return the K8P model with the settings' effects and profile overrides."""
    profile = K8P
    for name, field in (("time_constant_s", "response_time_s"),
                        ("dead_band_pa", "dead_band_pa"), ("hysteresis_pa", "hysteresis_pa"),
                        ("repeatability_pa", "repeatability_pa")):
        value = getattr(settings, name)
        if value is not None:
            profile = dataclasses.replace(profile, **{field: value})
    return RegulatorModel(profile, tuple(settings.effects), seed=settings.seed)


def front_end(protocol: str):
    """Give the module simulating a protocol's device (its registry entry's ``simulator``).

    Parameters
    ----------
    protocol : str
        A key of :data:`controller.link.protocols.PROTOCOLS`.

    Raises
    ------
    InvalidSetting
        An unknown protocol, naming the known ones.
    """
    try:
        simulator = info(protocol).simulator
    except ControllerError:
        raise InvalidSetting(f"protocol {protocol!r}: one of {', '.join(PROTOCOLS)}") from None
    return importlib.import_module(f"{__package__}.{simulator}")


def build_server(settings: SimSettings):
    """Give the device behind its protocol's front end, ready to serve."""
    module = front_end(settings.protocol)
    return module.simulated(settings, regulator_model(settings))


def socket_address(port: str) -> tuple[str, int]:
    """(host, port number) of socket://HOST:PORT; InvalidSetting otherwise."""
    host, _, number = port[len("socket://"):].rpartition(":")
    try:
        value = int(number)
    except ValueError:
        value = -1
    if not port.startswith("socket://") or not 0 <= value <= 65535:
        raise InvalidSetting(f"port {port!r}: 'pty' or socket://HOST:PORT (a port number from "
                             "0 to 65535; a separate process cannot serve loop://, use "
                             "controller.RegulatorServer in-process)")
    return host or "127.0.0.1", value


def run(settings: SimSettings, announce=lambda line: print(line, flush=True)) -> int:
    """Build the server and serve it until interrupted (see serve)."""
    return serve(build_server(settings), settings.port, settings.protocol, announce)


def serve(server, port: str, protocol: str = "ascii",
          announce=lambda line: print(line, flush=True)) -> int:
    """Serve until interrupted; announce(port) first.

    Returns the exit status (130 after Ctrl-C, 143 after SIGTERM, as for every command); raises
    InvalidSetting for a port it cannot serve on.

    A signal stops the device, and the serving loop, which polls it, ends
    at its next turn and closes its port: raised inside the loop instead,
    it could land in the middle of a reply being written, or of a
    library's own callbacks, which then printed their tracebacks.
    """
    status = []

    def stop(signum, _frame) -> None:
        status.append(128 + signum)  # the command line's statuses (docs/cli.md)
        server.device.stopped = True
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop)
    try:
        code = _serve(server, port, protocol, announce)
    finally:
        for device in getattr(server, "devices", [server.device]):  # (an array's: each one)
            device.finish()
    return status[0] if status else code


def _serve(server, port, protocol, announce):
    return front_end(protocol).serve_on(server, port, announce)
