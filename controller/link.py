"""Opening a regulator: a port URL and a protocol name in, a driver out.

    with open_regulator("/dev/ttyUSB0") as driver:        # the ASCII bridge
        driver.set_pressure(5e3)

The port is anything pyserial opens (a device path, a pseudo-terminal's
path, ``socket://HOST:PORT``). A protocol is a function (port, profile,
timeout_s, retries) -> RegulatorDriver registered in PROTOCOLS; adding one
(Modbus RTU) is a codec or driver plus one entry here.
"""
from .codec import Codec
from .driver import K8PDriver
from .errors import ControllerError
from .profile import K8P
from .transport import SerialTransport


def _ascii(port, profile, timeout_s, retries):
    transport = SerialTransport(port)
    return K8PDriver(Codec(transport, timeout_s=timeout_s, retries=retries), profile,
                     transport=transport)


PROTOCOLS = {"ascii": _ascii}


def open_regulator(port, protocol="ascii", profile=K8P, timeout_s=0.05, retries=2):
    """A driver for the regulator on port, speaking protocol (see PROTOCOLS)."""
    if protocol not in PROTOCOLS:
        raise ControllerError(f"protocol {protocol!r}: unknown; known: "
                              f"{', '.join(sorted(PROTOCOLS))}")
    return PROTOCOLS[protocol](port, profile, timeout_s, retries)
