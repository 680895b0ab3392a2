"""The control law.

The table's inverse interpolant, the setpoint chain, open and closed loop, the friction-aware
feed-forward and the one control loop.
"""
from membrane.exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ForceController": "interpolant", "SetpointChain": "setpoints",
    "SafetyCeiling": "setpoints", "DeviceRange": "setpoints", "RateLimiter": "setpoints",
    "Quantiser": "setpoints", "OpenLoop": "law", "ClosedLoop": "law", "default_gains": "law",
    "ControlLoop": "loop", "DriverPort": "loop", "RegulatorProfile": "datasheet",
    "K8P": "datasheet", "FrictionFeedForward": "friction_feedforward",
})
