"""Regulator drivers: the typed interface the control loop talks to, and the
K8P driver behind its serial bridge.

A driver knows commands and units, not bytes. :class:`RegulatorDriver` is the
interface every protocol implements (identify, set_pressure, read_pressure,
vent, close); :class:`K8PDriver` implements it over any codec with
``request(cmd, arg) -> fields`` (controller/codec.py is the ASCII one). A
second protocol (Modbus RTU to an analogue-output module) is a codec or a
driver of its own plus an entry in controller.link.PROTOCOLS.
"""
import math

from .errors import GarbledReply


class RegulatorDriver:
    """What a control loop needs of a pressure regulator (pressures in Pa)."""

    profile = None  # the controller.profile.RegulatorProfile it drives

    def identify(self):
        """A one-line identity string of the device."""
        raise NotImplementedError

    def set_pressure(self, pressure_pa):
        """Command a pressure; returns the output pressure read back."""
        raise NotImplementedError

    def read_pressure(self):
        raise NotImplementedError

    def vent(self):
        """Command 0 Pa and release the output (the safe state)."""
        raise NotImplementedError

    def close(self):
        """Release the link (the transport); the driver is unusable after."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class K8PDriver(RegulatorDriver):
    def __init__(self, codec, profile, transport=None):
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

    def identify(self):
        fields = self.codec.request("ID")
        return ":".join(fields)

    def set_pressure(self, pressure_pa):
        """Command a pressure (Pa, already through the setpoint chain); returns
        the regulator's output pressure read back in the same exchange."""
        if not (math.isfinite(pressure_pa) and 0.0 <= pressure_pa <= self.profile.full_scale_pa):
            raise ValueError(f"set_pressure({pressure_pa!r} Pa): outside the device range "
                             f"[0, {self.profile.full_scale_pa:g}] Pa")
        return self._value(self.codec.request("SET", f"{pressure_pa:.3f}"), "SET")

    def read_pressure(self):
        return self._value(self.codec.request("GET"), "GET")

    def vent(self):
        self.codec.request("VENT")

    def close(self):
        if self.transport is not None:
            self.transport.close()
