"""The device link: bytes to and from a regulator.

Transport, codec and driver per protocol, the protocol registry, device profiles, streaming, and
the simulated devices (sim/) that answer on real ports.
"""
from membrane.exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "open_regulator": "protocols", "PROTOCOLS": "protocols", "RegulatorDriver": "driver",
    "K8PDriver": "driver", "Codec": "ascii_codec", "SerialTransport": "transport",
    "ModbusDriver": "modbus_driver", "DeviceProfile": "register_map",
    "load_profile": "register_map", "run_stream": "stream", "HeightSource": "stream",
    "StreamReport": "stream",
})
