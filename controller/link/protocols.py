"""Opening a regulator: a port URL and a protocol name in, a driver out.

    with open_regulator("/dev/ttyUSB0") as driver:        # the ASCII bridge
        driver.set_pressure(5e3)

    with open_regulator("/dev/ttyUSB0", "modbus", device_profile="devices/generic_ao.toml",
                        unit_id=3) as driver:                # an RS-485 module

The port is anything pyserial opens (a device path, a pseudo-terminal's
path, ``socket://HOST:PORT``) and, for Modbus, ``tcp://HOST:PORT`` (Modbus
TCP). A protocol is a function (port, profile, timeout_s, retries,
**options) -> RegulatorDriver registered in PROTOCOLS: ascii (the serial
bridge's wire format, ascii_codec.py) and modbus (Modbus RTU or TCP to an
analogue I/O module, modbus_driver.py; options device_profile, the module's
register map as a DeviceProfile or a TOML path, required, and unit_id).
"""
from .ascii_codec import Codec
from .driver import K8PDriver
from ..errors import ControllerError, InvalidSetting
from ..control.datasheet import K8P
from .transport import SerialTransport


def _ascii(port, profile, timeout_s, retries, **options):
    if options:
        raise InvalidSetting(f"the ascii protocol takes no {', '.join(sorted(options))}")
    if port.startswith("tcp://"):
        raise InvalidSetting(f"port {port!r}: tcp:// is Modbus TCP (--protocol modbus); the "
                             "serial bridge over TCP is socket://HOST:PORT")
    transport = SerialTransport(port)
    return K8PDriver(Codec(transport, timeout_s=timeout_s, retries=retries), profile,
                     transport=transport)


def _modbus(port, profile, timeout_s, retries, unit_id=None, device_profile=None):
    from .modbus_driver import ModbusDriver
    return ModbusDriver(port, device_profile, timeout_s=timeout_s, retries=retries,
                        unit_id=unit_id, base_profile=profile)


PROTOCOLS = {"ascii": _ascii, "modbus": _modbus}


def open_regulator(port, protocol="ascii", profile=K8P, timeout_s=0.05, retries=2, **options):
    """A driver for the regulator on a port.

    Parameters
    ----------
    port : str
        A serial device (/dev/ttyUSB0), a pseudo-terminal, or socket://HOST:PORT.
    protocol : str
        A key of PROTOCOLS: "ascii" (the serial bridge) or "modbus" (an
        analogue-output module, which also needs device_profile).
    profile : RegulatorProfile
        The regulator's datasheet figures (default: the K8P's, assumed).
    timeout_s, retries : float, int
        A reply's timeout and how often a request is tried again.
    **options
        The protocol's own: device_profile, unit_id (Modbus).

    Returns
    -------
    RegulatorDriver
        A context manager; leaving it vents the regulator and closes the port.

    Raises
    ------
    ControllerError
        An unknown protocol, or a port that cannot be opened.
    """
    if protocol not in PROTOCOLS:
        raise ControllerError(f"protocol {protocol!r}: unknown; known: "
                              f"{', '.join(sorted(PROTOCOLS))}")
    options = {k: v for k, v in options.items() if v is not None}
    return PROTOCOLS[protocol](port, profile, timeout_s, retries, **options)
