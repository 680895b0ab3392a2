"""Regulator drivers.

The typed interface the control loop talks to, and the K8P driver behind its serial bridge.

A driver knows commands and units, not bytes. :class:`RegulatorDriver` is the
interface every protocol implements (identify, set_pressure, read_pressure,
vent, close, and a rig's sensors: ``sensors``, ``read_sensors``, which the
base answers with "none"); :class:`K8PDriver` implements it over any codec with
``request(cmd, arg) -> fields`` (controller/link/ascii_codec.py is the ASCII one). A
second protocol (Modbus RTU to an analogue-output module) is a codec or a
driver of its own plus an entry in controller.link.PROTOCOLS.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from ..control.datasheet import RegulatorProfile
from ..errors import GarbledReply, InvalidSetting, NotVented

if TYPE_CHECKING:
    from .ascii_codec import Codec
    from .sensors import SensorInput
    from .transport import SerialTransport


VENT_POLL_S = 0.005  # s between readbacks while a vent settles
VENT_LINK_S = 0.05  # s the link's exchanges may add to a vent's settling


def wait_vented(read, profile, what: str = "the output", lead: str = "vent: "):
    """Poll read() (Pa) until it reads as vented; the pressure then.

    NotVented (its message ``lead`` + ``what`` reads ...) if it does not within the
    regulator's vent time (``profile.vent_time_s``, and VENT_LINK_S for the link).
    """
    limit = profile.vented_pa
    start = time.perf_counter()
    deadline = start + profile.vent_time_s + VENT_LINK_S
    while True:
        pressure = read()
        if pressure <= limit:
            return pressure
        if time.perf_counter() > deadline:
            raise NotVented(f"{lead}{what} reads {pressure:.6g} Pa "
                            f"{time.perf_counter() - start:.3f} s after the vent, above the "
                            f"{limit:.6g} Pa of a vented regulator")
        time.sleep(VENT_POLL_S)


class RegulatorDriver:
    """What a control loop needs of a pressure regulator (pressures in Pa)."""

    profile: RegulatorProfile | None = None  # the regulator's datasheet figures
    sensors: tuple = ()  # a rig's sensors on the same device (SensorInput); a bare regulator has none

    @property
    def source(self) -> str:
        """What messages name the device by (its profile's path, its port)."""
        return getattr(self, "port", type(self).__name__)

    @property
    def readback_step_pa(self) -> float:
        """Pa, the smallest step the pressure read back moves by (0 without a profile)."""
        return 0.0 if self.profile is None else self.profile.resolution_pa

    def sensor(self, name: str) -> SensorInput | None:
        """Give the sensor called ``name`` ("height" or "force"), or None if the device has none."""
        return next((s for s in self.sensors if s.name == name), None)

    def read_sensors(self) -> dict[str, float]:
        """Read the rig's sensors: ``{name: value}`` in m or N.

        Raises
        ------
        InvalidSetting
            The device carries no sensors (the base's answer: a protocol with
            sensors overrides this).
        SensorFault
            A reading outside its sensor's range, naming the sensor.
        """
        raise InvalidSetting(f"{self.source}: this {type(self).__name__} reads no sensors")

    def read_sensor_counts(self, sensor: SensorInput) -> float:
        """Read the raw number on a sensor's register(s), before its scale and offset.

        Parameters
        ----------
        sensor : SensorInput
            One of :attr:`sensors` (for calibration).

        Raises
        ------
        InvalidSetting
            The device carries no sensors.
        """
        raise InvalidSetting(f"{self.source}: this {type(self).__name__} reads no sensors")

    def identify(self) -> str:
        """Return a one-line identity string of the device."""
        raise NotImplementedError

    def wire_value(self, pressure_pa: float) -> float:
        """Return the command as the link will carry it, and what a log records.

        Parameters
        ----------
        pressure_pa : float
            Pa, the command.

        Returns
        -------
        float
            Pa, never above ``pressure_pa`` (a ceiling is kept to the letter).
        """
        return float(pressure_pa)

    def set_pressure(self, pressure_pa: float) -> float:
        """Command a pressure.

        Parameters
        ----------
        pressure_pa : float
            Pa, already through the setpoint chain, within the device's range.

        Returns
        -------
        float
            Pa, the output pressure read back.

        Raises
        ------
        InvalidSetting
            Outside the device's range.
        ProtocolError
            The device did not answer, or answered garbled.
        """
        raise NotImplementedError

    def read_pressure(self) -> float:
        """Return the output pressure the device reads back, in Pa."""
        raise NotImplementedError

    def vent(self) -> None:
        """Command the safe output (0 Pa) and read it back.

        Raises
        ------
        NotVented
            The output did not read as vented (``profile.vented_pa``) within
            the time a vent takes (``profile.vent_time_s``).
        ProtocolError
            The device did not answer.
        """
        raise NotImplementedError

    def _confirm_vented(self, read, what: str = "the output"):
        """Poll read() (Pa) until it reads as vented (:func:`wait_vented`)."""
        if self.profile is None:
            raise InvalidSetting(f"{self.source}: no regulator profile to tell a vent by")
        return wait_vented(read, self.profile, what)

    def close(self) -> None:
        """Release the link (the transport); the driver is unusable after."""

    def __enter__(self):
        """Enter the driver's context; leaving it closes the link."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the link, whatever ended the block (``exc``)."""
        self.close()


class K8PDriver(RegulatorDriver):
    """A Camozzi K8P behind its serial bridge's ASCII protocol.

    Parameters
    ----------
    codec : Codec
        The request/response layer (``request(cmd, arg) -> fields``).
    profile : RegulatorProfile
        The regulator's datasheet figures (``K8P``).
    transport : SerialTransport, optional
        Closed with the driver, if given.
    """

    profile: RegulatorProfile  # (always set: the datasheet figures it drives by)

    def __init__(self, codec: Codec, profile: RegulatorProfile,
                 transport: SerialTransport | None = None) -> None:
        self.codec = codec
        self.profile = profile
        self.transport = transport  # closed with the driver, if given

    def _value(self, fields, cmd):
        try:
            value = float(fields[0])
        except (IndexError, ValueError):
            raise GarbledReply(f"{cmd}: reply {fields!r} carries no number") from None
        if not math.isfinite(value):
            raise GarbledReply(f"{cmd}: reply value {value!r} is not finite")
        return value

    def identify(self) -> str:
        """Give the bridge's identity line."""
        fields = self.codec.request("ID")
        return ":".join(fields)

    WIRE_DECIMALS = 3  # SET:<pa> carries mPa

    def wire_value(self, pressure_pa: float) -> float:
        """Round a command down to the wire's 3 decimals.

        Round down to the wire's 3 decimals, so that the value sent is never above the one
        asked for (a ceiling of 219.7266 Pa sends 219.726, not 219.727).

        Parameters
        ----------
        pressure_pa : float
            Pa.

        Returns
        -------
        float
            Pa, as ``SET`` carries it.
        """
        scale = 10 ** self.WIRE_DECIMALS
        k = math.floor(pressure_pa * scale)
        while k > 0 and float(f"{k / scale:.{self.WIRE_DECIMALS}f}") > pressure_pa:
            k -= 1  # the product or the decimal rounded up
        return float(f"{max(k, 0) / scale:.{self.WIRE_DECIMALS}f}")

    def set_pressure(self, pressure_pa: float) -> float:
        """Command a pressure; the value sent is ``wire_value(pressure_pa)``.

        Parameters
        ----------
        pressure_pa : float
            Pa, already through the setpoint chain, in [0, full scale].

        Returns
        -------
        float
            Pa, the output pressure read back in the same exchange.
        """
        if not (math.isfinite(pressure_pa) and 0.0 <= pressure_pa <= self.profile.full_scale_pa):
            raise InvalidSetting(f"set_pressure({pressure_pa!r} Pa): outside the device range "
                             f"[0, {self.profile.full_scale_pa:g}] Pa")
        sent = self.wire_value(pressure_pa)
        return self._value(self.codec.request("SET", f"{sent:.{self.WIRE_DECIMALS}f}"), "SET")

    def read_pressure(self) -> float:
        """Read the output pressure back, in Pa."""
        return self._value(self.codec.request("GET"), "GET")

    def vent(self) -> None:
        """VENT, then GET until the output reads as vented (NotVented if not)."""
        self.codec.request("VENT")
        self._confirm_vented(self.read_pressure)

    def close(self) -> None:
        """Close the transport."""
        if self.transport is not None:
            self.transport.close()
