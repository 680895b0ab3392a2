"""Every exception the controller package raises, in one place.

ControllerError is the base. Device faults (the regulator cannot be talked
to) are ProtocolError and its subclasses: the CLI maps them to exit status 1.
Bad input (a query outside the table, a malformed scene) is also a
ValueError, exit status 2.
"""


class ControllerError(Exception):
    """Base class: anything the controller refuses or cannot do."""


class ProtocolError(ControllerError):
    """The device cannot be talked to: the message says why."""


class DeviceTimeout(ProtocolError):
    """No valid reply in time, after every retry."""


class GarbledReply(ProtocolError):
    """Replies arrived but failed their checksum or did not parse."""


class DeviceError(ProtocolError):
    """The device answered with an error (ER)."""

    code: int | None = None  # a Modbus exception reply's code, where one came


class PortVanished(ProtocolError):
    """The port went away (device unplugged, simulator gone)."""


class WriteTimedOut(PortVanished):
    """A write to the port did not complete within its write timeout.

    A peer that stopped reading, or this process stopped while it wrote (pyserial checks
    the timeout after a write that went through): a control loop whose tick took longer
    than the regulator's watchdog reports it as the stall it was (control/loop.py).
    """


class NotVented(ProtocolError):
    """After a vent, the regulator's output did not read back as safe."""


class SensorFault(ProtocolError):
    """A rig's sensor reads outside its range, or its register cannot be read."""


class RigLimit(ProtocolError):
    """The rig went where a stream may not take it.

    A measured force above the force limit, or a plate outside the table's heights. Handled as
    a device fault is: the regulator vents, the log is written, exit 1.
    """


class ReadbackFault(ProtocolError):
    """The pressure read back departed from the command for too long.

    The pressure read back departed from the command for longer than the regulator's settling
    time: the regulator, its supply or the module is not doing what it is told.
    """


class StreamAborted(ControllerError):
    """A device fault stopped the stream (after a vent was attempted).

    ``log``: the ticks logged before it stopped (a DataFrame), where there were any.
    """

    log = None


class Stalled(ControllerError):
    """The controller itself stalled for longer than the regulator's watchdog.

    The regulator has vented, and resuming would surprise whoever stands at the rig.
    """


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised as an exception (by the CLI's handler) so that every `finally` runs.

    The regulator is vented, logs are written, child processes end. A KeyboardInterrupt, as
    Ctrl-C is.
    """


class StreamStopped(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a stream, the regulator vented and the ticks logged.

    Ctrl-C or SIGTERM stopped a stream after the regulator was vented (if it answered) and the
    ticks so far were logged.
    """

    def __init__(self, message: str, ticks, vented, terminated) -> None:
        super().__init__(message)
        self.ticks, self.vented, self.terminated = ticks, vented, terminated
        self.log = None  # the ticks logged (a DataFrame), set by the stream


class OutOfTableError(ControllerError, ValueError):
    """A query outside the table's grid (and clamping was not asked for)."""


class SceneError(ControllerError, ValueError):
    """A scene that cannot be run; the message names the key."""


class TableMismatch(ControllerError, ValueError):
    """A table the controller cannot use (wrong kind, nodes without an equilibrium)."""


class InvalidSetting(ControllerError, ValueError):
    """A setting or an input the controller cannot take.

    A setting or an input the controller cannot take (a ceiling, a rate, a height trajectory, a
    command outside the device's range).
    """
