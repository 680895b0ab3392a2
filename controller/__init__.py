"""Force control of the membrane through a proportional regulator.

Three subpackages, each importing only those before it (docs/architecture.md):
``control`` (the table's interpolant, the setpoint chain, open and closed
loop, the one control loop), ``link`` (transports, codecs, drivers, the
protocol registry, device profiles, streaming and the simulated devices) and
``replay`` (scenes, effects, plants, the replay of Experiment 2). The names
below load their module on first use.
"""
from membrane.exports import lazy_exports

_WHERE = {
    "ControllerError": "errors", "DeviceError": "errors", "DeviceTimeout": "errors",
    "GarbledReply": "errors", "OutOfTableError": "errors", "PortVanished": "errors",
    "ProtocolError": "errors", "SceneError": "errors", "StreamAborted": "errors",
    "TableMismatch": "errors", "SensorFault": "errors", "RigLimit": "errors",
    "ForceController": "control.interpolant", "OpenLoop": "control.law",
    "ClosedLoop": "control.law", "ControlLoop": "control.loop", "DriverPort": "control.loop",
    "K8P": "control.datasheet", "RegulatorProfile": "control.datasheet",
    "DeviceRange": "control.setpoints", "Quantiser": "control.setpoints",
    "RateLimiter": "control.setpoints", "SafetyCeiling": "control.setpoints",
    "SetpointChain": "control.setpoints",
    "Codec": "link.ascii_codec", "K8PDriver": "link.driver", "RegulatorDriver": "link.driver",
    "PROTOCOLS": "link.protocols", "open_regulator": "link.protocols",
    "HeightSource": "link.stream", "StreamReport": "link.stream", "run_stream": "link.stream",
    "run_sensed_stream": "link.rig_stream",
    "SerialTransport": "link.transport", "DeviceProfile": "link.register_map",
    "ALL_EFFECTS": "link.sim.regulator", "RegulatorModel": "link.sim.regulator",
    "AsciiFrontEnd": "link.sim.ascii_server", "RegulatorServer": "link.sim.ascii_server",
    "run_replay": "replay.run", "load_scene": "replay.scene", "parse_scene": "replay.scene",
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _WHERE)
