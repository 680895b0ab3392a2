"""Force control of the membrane through a proportional regulator.

Layers, each importing only those above it (docs/architecture.md): the
control law (interpolant.py, setpoints.py, law.py, loop.py), the device link
(transport -> codec -> driver, link.py's factory, the simulated device) and
the replay of Experiment 2 (scene.py, effects.py, replay.py).
"""
from .codec import Codec
from .driver import K8PDriver, RegulatorDriver
from .errors import (ControllerError, DeviceError, DeviceTimeout, GarbledReply, OutOfTableError,
                     PortVanished, ProtocolError, SceneError, StreamAborted, TableMismatch)
from .interpolant import ForceController
from .law import OpenLoop
from .link import PROTOCOLS, open_regulator
from .loop import ControlLoop, DriverPort
from .profile import K8P, RegulatorProfile
from .setpoints import DeviceRange, Quantiser, RateLimiter, SafetyCeiling, SetpointChain
from .simulator import ALL_EFFECTS, AsciiFrontEnd, RegulatorModel, RegulatorServer
from .stream import HeightSource, StreamReport, run_stream
from .transport import SerialTransport

__all__ = [
    "ForceController", "OutOfTableError", "TableMismatch", "SetpointChain", "SafetyCeiling",
    "DeviceRange", "RateLimiter", "Quantiser", "OpenLoop", "ControlLoop", "DriverPort",
    "RegulatorProfile", "K8P", "RegulatorModel", "RegulatorServer", "AsciiFrontEnd",
    "ALL_EFFECTS", "Codec", "ControllerError", "ProtocolError", "DeviceTimeout", "GarbledReply",
    "DeviceError", "RegulatorDriver", "K8PDriver", "SerialTransport", "PortVanished",
    "PROTOCOLS", "open_regulator", "HeightSource", "StreamAborted", "StreamReport",
    "run_stream", "SceneError",
]
