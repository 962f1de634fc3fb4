#!/usr/bin/python3
"""Downstream Modbus server for the facecap tests (Debian's pymodbus: 3.0 in bookworm, 3.8 in trixie): TCP or RTU,
logs each register write.

Prints "READY <port>" once it serves (port 0 for RTU), then appends "<unit> <address> <hex bytes>" to --log
for every holding-register write, before answering it. Exits by itself after --lifetime seconds.
"""
import argparse
import asyncio
import os
import time

from pymodbus.datastore import ModbusSequentialDataBlock, ModbusServerContext, ModbusSlaveContext

try:  # pymodbus 3.0 (Debian 12)
    from pymodbus.server.async_io import ModbusSerialServer, ModbusTcpServer
    from pymodbus.transaction import ModbusRtuFramer, ModbusSocketFramer
    FRAMER_API = False
    ADDRESS_OFFSET = 0
except ImportError:  # pymodbus 3.7+ (Debian 13): framers by FramerType, servers listen()
    from pymodbus import FramerType
    from pymodbus.server import ModbusSerialServer, ModbusTcpServer
    FRAMER_API = True
    ADDRESS_OFFSET = 1


class LoggingBlock(ModbusSequentialDataBlock):
    """Holding registers that log every write; a "slow" server sleeps before answering."""

    def __init__(self, unit, log, slow_s):
        super().__init__(0, [0] * 1024)
        self.unit, self.log, self.slow_s = unit, log, slow_s

    def setValues(self, address, values):  # noqa: N802 (pymodbus API)
        if not isinstance(values, list):
            values = [values]
        data = b"".join(int(v).to_bytes(2, "big") for v in values)
        # pymodbus 3.8's context always adds 1 to the protocol address (3.0 did not, with zero_mode).
        self.log.write(f"{self.unit} {address - ADDRESS_OFFSET} {data.hex()}\n")
        self.log.flush()
        if self.slow_s:
            time.sleep(self.slow_s)
        super().setValues(address, values)


async def serve(args):
    log = open(args.log, "a", encoding="ascii")
    block = LoggingBlock(args.unit, log, args.slow_ms / 1000.0)
    slave = ModbusSlaveContext(hr=block) if FRAMER_API else ModbusSlaveContext(hr=block, zero_mode=True)
    context = ModbusServerContext(slaves={args.unit: slave}, single=False)
    if FRAMER_API and args.mode == "tcp":
        server = ModbusTcpServer(context, framer=FramerType.SOCKET, address=("127.0.0.1", args.port))
        await server.listen()
        port = server.transport.sockets[0].getsockname()[1]
    elif FRAMER_API:
        server = ModbusSerialServer(context, framer=FramerType.RTU, port=args.device, baudrate=args.baud,
                                    bytesize=8, parity="N", stopbits=1, timeout=0.05)
        await server.listen()
        port = 0
    elif args.mode == "tcp":
        server = ModbusTcpServer(context, ModbusSocketFramer, None, ("127.0.0.1", args.port),
                                 allow_reuse_address=True)
        asyncio.create_task(server.serve_forever())
        await server.serving
        port = server.server.sockets[0].getsockname()[1]
    else:
        server = ModbusSerialServer(context, ModbusRtuFramer, port=args.device, baudrate=args.baud,
                                    bytesize=8, parity="N", stopbits=1, timeout=0.05)
        await server.start()
        port = 0
    print(f"READY {port}", flush=True)
    await asyncio.sleep(args.lifetime)
    log.close()
    os._exit(0)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("mode", choices=["tcp", "rtu"])
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--device", default="")
    parser.add_argument("--baud", type=int, default=115200)
    parser.add_argument("--unit", type=int, default=1)
    parser.add_argument("--log", required=True)
    parser.add_argument("--slow-ms", type=float, default=0)
    parser.add_argument("--lifetime", type=float, default=30)
    asyncio.run(serve(parser.parse_args()))


if __name__ == "__main__":
    main()
