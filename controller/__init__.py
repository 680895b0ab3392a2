"""Force control of the membrane through a proportional regulator.

Layers, each importing only those above it (docs/architecture.md): the
control law (interpolant.py, setpoints.py, law.py, loop.py), the device link
(transport -> codec -> driver, link.py's factory, the simulated device) and
the replay of Experiment 2 (scene.py, effects.py, replay.py).

The names below load their module on first use (PEP 562), so that the
command line can register the simulator's options without importing the
whole package.
"""
import importlib

_WHERE = {
    "Codec": "codec", "K8PDriver": "driver", "RegulatorDriver": "driver",
    "ControllerError": "errors", "DeviceError": "errors", "DeviceTimeout": "errors",
    "GarbledReply": "errors", "OutOfTableError": "errors", "PortVanished": "errors",
    "ProtocolError": "errors", "SceneError": "errors", "StreamAborted": "errors",
    "TableMismatch": "errors", "ForceController": "interpolant", "OpenLoop": "law",
    "PROTOCOLS": "link", "open_regulator": "link", "ControlLoop": "loop", "DriverPort": "loop",
    "K8P": "profile", "RegulatorProfile": "profile", "DeviceRange": "setpoints",
    "Quantiser": "setpoints", "RateLimiter": "setpoints", "SafetyCeiling": "setpoints",
    "SetpointChain": "setpoints", "ALL_EFFECTS": "simulator", "AsciiFrontEnd": "simulator",
    "RegulatorModel": "simulator", "RegulatorServer": "simulator", "HeightSource": "stream",
    "StreamReport": "stream", "run_stream": "stream", "SerialTransport": "transport",
}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
