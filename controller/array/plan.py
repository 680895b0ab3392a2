"""Which requests a tick of an array makes: its writes, in as few as the register map allows.

The outputs of channels whose registers follow one another, each of a channel that allows
function 16 (write multiple registers), are written in one request; every other channel's
output in its own, with its own function. (Reads: modbus_plan.read_blocks over every
channel's inputs, named ``channel.input``.)
"""
from __future__ import annotations

from dataclasses import dataclass

from ..link.modbus_frames import WRITE_MAX


@dataclass(frozen=True)
class WriteRun:
    """One write request's registers and the channels whose outputs they are.

    Attributes
    ----------
    function : int
        6 (one register) or 16 (several).
    address : int
        The first output register.
    channels : tuple of int
        The channels' indices (in the array's order), one a register from ``address``.
    """

    function: int
    address: int
    channels: tuple


def write_runs(channels) -> list:
    """Return the writes that set every channel's output, in register order."""
    order = sorted(range(len(channels)), key=lambda k: channels[k].device.out_register)
    runs: list[WriteRun] = []
    for k in order:
        d = channels[k].device
        last = runs[-1] if runs else None
        if last is not None and last.function == 16 and d.out_function == 16 \
                and last.address + len(last.channels) == d.out_register \
                and len(last.channels) < WRITE_MAX:
            runs[-1] = WriteRun(16, last.address, last.channels + (k,))
        else:
            runs.append(WriteRun(d.out_function, d.out_register, (k,)))
    return runs
