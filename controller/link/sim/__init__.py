"""Simulated devices behind real ports.

The K8P regulator's physics, the device (watchdog, faults), its ASCII bridge and its Modbus module,
and serving them as a process.
"""
from .ascii_server import AsciiFrontEnd, RegulatorServer
from .device import SimulatedDevice
from .regulator import ALL_EFFECTS, RegulatorModel
from .serve import SimSettings

__all__ = ["ALL_EFFECTS", "RegulatorModel", "SimulatedDevice", "AsciiFrontEnd",
           "RegulatorServer", "SimSettings"]
