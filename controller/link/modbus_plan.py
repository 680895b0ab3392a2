"""Which registers a tick reads, in as few requests as the register map allows.

The monitor and the sensors that sit in one run of contiguous registers of one function are read in
one request (at most 125 registers), each input taking its registers back out of the reply by its
offset.
"""
from __future__ import annotations

from dataclasses import dataclass

from .modbus_frames import READ_MAX


@dataclass(frozen=True)
class ReadBlock:
    """One read request's registers and the inputs they hold.

    Attributes
    ----------
    function : int
        3 (holding) or 4 (input registers).
    address : int
        The block's first register.
    quantity : int
        Registers in the block.
    members : tuple of (str, int, int)
        Each input's name, its first register's offset in the block, and
        its width (1 or 2 registers).
    """

    function: int
    address: int
    quantity: int
    members: tuple

    def holds(self, name: str) -> bool:
        """Whether the input called ``name`` is read in this block."""
        return any(member[0] == name for member in self.members)

    def split(self, registers) -> dict:
        """{name: its registers} from a reply's ``registers``."""
        return {name: tuple(registers[offset:offset + width])
                for name, offset, width in self.members}


def read_blocks(inputs, merged: bool = True) -> list:
    """Return the blocks of requests that read ``inputs``.

    Return the blocks that read ``inputs`` ((name, function, register, width) each,
    non-overlapping): contiguous runs of one function merged, unless ``merged`` is False (one
    request an input).
    """
    if not merged:
        return [ReadBlock(f, r, w, ((name, 0, w),)) for name, f, r, w in inputs]
    blocks: list[ReadBlock] = []
    for name, function, register, width in sorted(inputs, key=lambda x: (x[1], x[2])):
        last = blocks[-1] if blocks else None
        if last is not None and last.function == function \
                and last.address + last.quantity == register \
                and last.quantity + width <= READ_MAX:
            blocks[-1] = ReadBlock(function, last.address, last.quantity + width,
                                   last.members + ((name, last.quantity, width),))
        else:
            blocks.append(ReadBlock(function, register, width, ((name, 0, width),)))
    return blocks
