"""pymodbus's own server and datastore, laid out as devices/generic_aio_rig.toml:
the device under test for this package's Modbus driver, which shares no code
with it (tests/test_link_peers.py).

    python tests/pymodbus_rig.py --framing rtu|socket|tcp --port PATH|HOST:PORT
        [--busy-at N] [--input R=V ...] [--holding R=V ...] [--channels N]
        [--fixed-monitor R=V ...]

Holding register 0 is the output; input register 0 the monitor, which follows
the output (an ideal regulator); input registers 1 and 2 the height (4000
counts: 10 mm) and the force (1000 counts: 1 N), unless --input sets them.
With --channels N (an array, devices/gripper3_rig.toml's layout), holding
registers 0 to N-1 are the outputs, input registers 0 to N-1 their monitors,
each following its own output, and N to 2N-1 the load cells (1000 counts
unless --input sets them); --fixed-monitor R=V holds monitor R at V whatever
its output (a regulator that does not vent). --busy-at N answers the N-th
request with exception 6 (device busy). Prints the port on stdout once
serving, then serves until SIGTERM.
"""
import argparse
import asyncio
import logging
import signal
import socket
import sys

from pymodbus.constants import ExcCodes
from pymodbus.framer import FramerType
from pymodbus.server import ModbusSerialServer, ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

logging.getLogger("pymodbus").setLevel(logging.CRITICAL)


def _pairs(items):
    return dict((int(k), int(v)) for k, v in (item.split("=") for item in items))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--framing", choices=("rtu", "socket", "tcp"), required=True)
    p.add_argument("--port", required=True)
    p.add_argument("--busy-at", type=int)
    p.add_argument("--input", action="append", default=[])
    p.add_argument("--holding", action="append", default=[])
    p.add_argument("--channels", type=int, default=1)
    p.add_argument("--fixed-monitor", action="append", default=[])
    args = p.parse_args()
    n = args.channels
    if n == 1:
        inputs = {0: 0, 1: 4000, 2: 1000, **_pairs(args.input)}
    else:
        inputs = {**{r: 0 for r in range(n)}, **{n + r: 1000 for r in range(n)},
                  **_pairs(args.input)}
    holding = {**{r: 0 for r in range(n)}, **_pairs(args.holding)}
    fixed = _pairs(args.fixed_monitor)
    state = {"output": [holding[r] for r in range(n)], "requests": 0}

    async def action(function_code, start_address, address, count, current_registers,
                     set_values):
        state["requests"] += 1
        if args.busy_at is not None and state["requests"] == args.busy_at:
            return ExcCodes.DEVICE_BUSY
        if set_values is not None:
            for i, value in enumerate(set_values):
                if 0 <= address + i < n:
                    state["output"][address + i] = int(value)
        if function_code == 4:
            for r in range(n):  # each monitor follows its output
                if start_address <= r < start_address + len(current_registers):
                    current_registers[r - start_address] = fixed.get(r, state["output"][r])
        return None

    def block(values):
        top = max(values) + 1
        return [SimData(0, count=top, values=[values.get(r, 0) for r in range(top)],
                        datatype=DataType.REGISTERS)]
    bits = [SimData(0, count=8, values=False, datatype=DataType.BITS)]
    device = SimDevice(id=1, simdata=(bits, list(bits), block(holding), block(inputs)),
                       action=action)
    asyncio.run(_serve(args, device))


async def _serve(args, device):
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    if args.framing == "rtu":
        server = ModbusSerialServer(device, port=args.port, framer=FramerType.RTU,
                                    baudrate=115200)
        announce = args.port
    else:
        host, _, number = args.port.rpartition(":")
        number = int(number)
        if number == 0:
            with socket.socket() as s:
                s.bind((host, 0))
                number = s.getsockname()[1]
        framer = FramerType.RTU if args.framing == "socket" else FramerType.SOCKET
        server = ModbusTcpServer(device, address=(host, number), framer=framer)
        announce = f"{'socket' if args.framing == 'socket' else 'tcp'}://{host}:{number}"
    await server.serve_forever(background=True)
    await asyncio.sleep(0.05)
    print(announce, flush=True)
    await stop.wait()
    await server.shutdown()


if __name__ == "__main__":
    sys.exit(main())
