"""Opening a regulator: a port URL and a protocol name in, a driver out.

    with open_regulator("/dev/ttyUSB0") as driver:        # the ASCII bridge
        driver.set_pressure(5e3)

    with open_regulator("/dev/ttyUSB0", "modbus", device_profile="devices/generic_ao.toml",
                        unit_id=3) as driver:                # an RS-485 module

The port is anything pyserial opens (a device path, a pseudo-terminal's
path, ``socket://HOST:PORT``) and, for Modbus, ``tcp://HOST:PORT`` (Modbus
TCP).

PROTOCOLS is the one list of protocols: the command line's ``--protocol``
choices, the simulated devices (``regulator-sim``) and the docs all read it.
Each entry is a function (port, profile, timeout_s, retries, **options) ->
RegulatorDriver registered with :func:`protocol`, which records what the
protocol is (:class:`ProtocolInfo`: a line for people, the options it takes,
whether its devices carry a rig's sensors, the module simulating one).
Adding a protocol is a driver module and one registered function here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..control.datasheet import K8P, RegulatorProfile
from ..errors import ControllerError, InvalidSetting
from .driver import RegulatorDriver

Opener = Callable[..., RegulatorDriver]


@dataclass(frozen=True)
class ProtocolInfo:
    """What a registered protocol is.

    Attributes
    ----------
    name : str
        Its key in PROTOCOLS and the command line's ``--protocol`` value.
    device : str
        What is on the far end, for messages ("a Modbus module").
    summary : str
        One line for people (the ``--help`` text).
    options : tuple of str
        The options :func:`open_regulator` passes it (besides the port).
    sensors : bool
        Whether its devices can carry a rig's height and force sensors.
    simulator : str
        The module of ``controller.link.sim`` that simulates its device: it has
        ``simulated(settings, model)`` and ``serve_on(server, port, announce)``.
    """

    name: str
    device: str
    summary: str
    options: tuple[str, ...]
    sensors: bool
    simulator: str


PROTOCOLS: dict[str, Opener] = {}


def protocol(name: str, device: str, summary: str, *, options: tuple[str, ...] = (),
             sensors: bool = False,
             simulator: str) -> Callable[[Opener], Opener]:
    """Register a driver factory in PROTOCOLS under ``name``.

    Parameters
    ----------
    name, device, summary, options, sensors, simulator
        As :class:`ProtocolInfo`'s.

    Returns
    -------
    callable
        The decorator; the factory is returned unchanged but for its ``info``.
    """
    def register(opener: Opener) -> Opener:
        entry = ProtocolInfo(name, device, summary, tuple(options), sensors, simulator)
        opener.info = entry  # type: ignore[attr-defined]
        PROTOCOLS[name] = opener
        return opener
    return register


def info(name: str) -> ProtocolInfo:
    """Give a registered protocol's :class:`ProtocolInfo`.

    Parameters
    ----------
    name : str
        A key of PROTOCOLS.

    Raises
    ------
    ControllerError
        An unknown protocol, naming the known ones.
    """
    if name not in PROTOCOLS:
        raise ControllerError(f"protocol {name!r}: unknown; known: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[name].info  # type: ignore[attr-defined]


def with_sensors() -> tuple[str, ...]:
    """Give the protocols whose devices can carry a rig's sensors."""
    return tuple(name for name in PROTOCOLS if info(name).sensors)


@protocol("ascii", "the serial bridge", "the serial bridge's wire format (ascii_codec.py) in front of the K8P",
          simulator="ascii_server")
def _ascii(port: str, profile: RegulatorProfile, timeout_s: float, retries: int,
           **options: Any) -> RegulatorDriver:
    from .ascii_codec import Codec
    from .driver import K8PDriver
    from .transport import SerialTransport
    if options:
        raise InvalidSetting(f"the ascii protocol takes no {', '.join(sorted(options))}")
    if port.startswith("tcp://"):
        raise InvalidSetting(f"port {port!r}: tcp:// is Modbus TCP (--protocol modbus); the "
                             "serial bridge over TCP is socket://HOST:PORT")
    transport = SerialTransport(port)
    return K8PDriver(Codec(transport, timeout_s=timeout_s, retries=retries), profile,
                     transport=transport)


@protocol("modbus", "a Modbus module", "Modbus RTU or TCP to an analogue I/O module driving the K8P "
          "(modbus_driver.py)", options=("device_profile", "unit_id"), sensors=True,
          simulator="modbus_module")
def _modbus(port: str, profile: RegulatorProfile, timeout_s: float, retries: int,
            unit_id: int | None = None, device_profile: Any = None) -> RegulatorDriver:
    from .modbus_driver import ModbusDriver
    return ModbusDriver(port, device_profile, timeout_s=timeout_s, retries=retries,
                        unit_id=unit_id, base_profile=profile)


def open_regulator(port: str, protocol: str = "ascii", profile: RegulatorProfile = K8P,
                   timeout_s: float = 0.05, retries: int = 2,
                   **options: Any) -> RegulatorDriver:
    """Give a driver for the regulator on a port.

    Parameters
    ----------
    port : str
        A serial device (/dev/ttyUSB0), a pseudo-terminal, socket://HOST:PORT
        or, for Modbus TCP, tcp://HOST:PORT.
    protocol : str
        A key of PROTOCOLS: "ascii" (the serial bridge) or "modbus" (an
        analogue I/O module, which also needs device_profile).
    profile : RegulatorProfile
        The regulator's datasheet figures (default: the K8P's, assumed).
    timeout_s, retries : float, int
        A reply's timeout and how often a request is tried again.
    **options
        The protocol's own (its ``info.options``): device_profile, unit_id
        (Modbus).

    Returns
    -------
    RegulatorDriver
        A context manager; leaving it vents the regulator and closes the port.

    Raises
    ------
    ControllerError
        An unknown protocol, or a port that cannot be opened.
    """
    opener = PROTOCOLS[info(protocol).name]
    options = {k: v for k, v in options.items() if v is not None}
    return opener(port, profile, timeout_s, retries, **options)
