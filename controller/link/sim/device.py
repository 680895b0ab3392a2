"""The simulated regulator as a device, apart from any wire format.

The regulator model (regulator.RegulatorModel), its watchdog and the device-level faults. A
protocol front end (ascii_server.AsciiFrontEnd, or the Modbus module in modbus_module.py) decodes
requests and calls these methods.

For tests that must tell a controller's vent from the device's own, the
device can keep its output when its client goes away (``disconnect_vent``
False) and write what vented it to a state log (``state_log``, JSON lines):
``command`` when a command first raises the output from vented, ``vent``
for a commanded vent, ``watchdog`` and ``disconnect`` for its own, ``stuck``
when an injected stuck valve takes hold, and ``exit`` with the output when
it stops.
"""
import json
import math
import time


class SimulatedDevice:
    """stall_after N requests.

    No more replies; exit_after N: the device stops (its port vanishes); stuck_after N: the
    output holds whatever it is, commands and vents notwithstanding, while replies go on (a
    stuck valve). watchdog_s: no valid setpoint for this long vents the output (default: the
    profile's).
    """

    def __init__(self, model, watchdog_s: float | None = None, stall_after=None, exit_after=None,
                 clock=time.monotonic, stuck_after=None, disconnect_vent: bool = True, state_log=None) -> None:
        self.model = model
        self.disconnect_vent = disconnect_vent
        self._log = open(state_log, "a", buffering=1) if state_log else None
        self._raised = False  # a command has raised the output since the last vent
        self.watchdog_s = model.profile.watchdog_s if watchdog_s is None else watchdog_s
        self.stall_after = stall_after
        self.exit_after = exit_after
        self.stuck_after = stuck_after
        self.clock = clock
        self.requests = 0
        self.watchdog_vents = 0
        self.disconnects = 0
        self._last_valid = None
        self.stopped = False

    def admit(self):
        """Count one request; False if a fault says to stay silent."""
        self.requests += 1
        if self.stuck_after is not None and self.requests == self.stuck_after + 1:
            self._record("stuck")
        if self.exit_after is not None and self.requests > self.exit_after:
            self.stopped = True
            return False
        return self.stall_after is None or self.requests <= self.stall_after

    @property
    def stuck(self):
        """Say whether the output has stuck (the stuck_after fault)."""
        return self.stuck_after is not None and self.requests > self.stuck_after

    def watchdog(self) -> None:
        """Vent if no request came within the watchdog's time."""
        if self.stuck:
            return
        now = self.clock()
        if (self._last_valid is not None and not self.model.vented
                and now - self._last_valid > self.watchdog_s):
            self.model.vent(now)
            self.watchdog_vents += 1
            self._record("watchdog")

    def identify(self) -> str:
        """Give the device's identity line."""
        p = self.model.profile
        return f"K8P-SIM,{p.full_scale_pa:g},{p.resolution_pa:.6g}"

    def set(self, value):
        """Return the output pressure after commanding value Pa; None if out of range."""
        now = self.clock()
        if not (math.isfinite(value) and 0.0 <= value <= self.model.profile.full_scale_pa):
            return None
        self._last_valid = now
        if self.stuck:
            return self.model.read(now)
        if value > 0.0 and not self._raised:
            self._raised = True
            self._record("command", command_pa=value)
        return self.model.set(value, now)

    def get(self):
        """Give the output pressure now, in Pa."""
        return self.model.read(self.clock())

    def vent(self, why: str = "vent") -> None:
        """Vent (unless stuck): a commanded vent, or the device's own (``why``)."""
        if not self.stuck:
            self.model.vent(self.clock())
        self._record(why)

    def disconnected(self) -> None:
        """Note that the client's link went away.

        Vent, as a bridge would (unless ``disconnect_vent`` is off).
        """
        self.disconnects += 1
        if self.disconnect_vent:
            self.vent("disconnect")

    def _record(self, event, **fields) -> None:
        if event not in ("command", "stuck"):
            self._raised = False
        if self._log is not None:
            now = self.clock()
            self._log.write(json.dumps({"t_s": now, "event": event, "stuck": self.stuck,
                                        "output_pa": self.model.read(now), **fields}) + "\n")

    def finish(self) -> None:
        """Stop the device: its last state logged."""
        if self._log is not None:
            self._record("exit")
            self._log.close()
            self._log = None
