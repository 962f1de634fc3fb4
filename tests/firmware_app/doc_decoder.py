#!/usr/bin/python3
"""Runs the packet decoder printed in docs/protocol.md (read from that file, not copied) on real data.

  doc_decoder.py udp --count N --lifetime S   bind 127.0.0.1:0, print "READY <port>", then one line per datagram
  doc_decoder.py hex HEX                      decode one packet given as hex
  doc_decoder.py log FILE                     decode each "<unit> <address> <hex>" line of a Modbus peer log
  doc_decoder.py udp2 --count N --lifetime S  version 2: bind, "READY <port>", then per datagram "SCHEMA <id>"
                                              or "PACKET <json>" (every field by its schema name)
  doc_decoder.py log2 FILE SCHEMA.json        version 2: each line of a Modbus peer log through the schema text

Each version-1 packet is printed as one canonical line (floats as their float32 bit patterns), or "ERROR <reason>".
"""
import json
import os
import re
import socket
import struct
import sys
import time
import zlib

DOCS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "protocol.md")


def load_decoder(name="decoder"):
    text = open(DOCS, encoding="utf-8").read()
    match = re.search(rf"<!-- {name}:begin -->\s*```python\n(.*?)```\s*<!-- {name}:end -->", text, re.S)
    if not match:
        sys.exit(f"{DOCS}: no decoder block between <!-- {name}:begin --> and <!-- {name}:end -->")
    namespace = {}
    exec(compile(match.group(1), DOCS + ":" + name, "exec"), namespace)  # noqa: S102 (our own document)
    return namespace


def udp2(args):
    """Version 2 over UDP: schemas as they come, packets through them (the documented decoder only)."""
    decoder = load_decoder("decoder2")
    count, lifetime = int(args.get("--count", "0")), float(args.get("--lifetime", "20"))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.bind(("127.0.0.1", 0))
    print(f"READY {sock.getsockname()[1]}", flush=True)
    schemas, received = {}, 0
    deadline = time.monotonic() + lifetime
    while received < count and time.monotonic() < deadline:
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        try:
            data = sock.recv(65536)
        except socket.timeout:
            break
        try:
            if data[:4] == b"FCSC":
                schema = decoder["decode_schema"](data)
                schemas[schema["schema_id"]] = schema
                print(f"SCHEMA {schema['schema_id']:08x}", flush=True)
                continue
            received += 1
            print("PACKET " + json.dumps(decoder["decode_packet_v2"](data, schemas)), flush=True)
        except ValueError as error:
            print(f"ERROR {error}", flush=True)
    print(f"DONE {received}", flush=True)


def log2(log_file, schema_file):
    """Version 2 from a Modbus peer's log, through the take's packet_schema.json."""
    decoder = load_decoder("decoder2")
    text = open(schema_file, "rb").read()
    schema = decoder["schema_from_text"](text, zlib.crc32(text))
    for line in open(log_file, encoding="ascii"):
        unit, address, data = line.split()
        try:
            print("PACKET " + json.dumps(decoder["decode_packet_v2"](bytes.fromhex(data), {schema["schema_id"]: schema})),
                  flush=True)
        except ValueError as error:
            print(f"ERROR {error}", flush=True)


def bits(value):
    return f"{struct.unpack('>I', struct.pack('>f', value))[0]:08x}"


def canonical(p):
    return (f"seq={p['frame_seq']} unit={p['unit_id']} session={p['session_id']} mono={p['mono_ns']} "
            f"real={p['real_ns']} state={p['state']} view={p['view_id']} "
            f"pose={','.join(bits(p[k]) for k in ('rx', 'ry', 'rz', 'scale', 'tx', 'ty'))} "
            f"aus={','.join(bits(a) for a in p['aus'])} residual={bits(p['residual'])} iter={p['iterations']}")


def show(decoder, data):
    try:
        print(canonical(decoder["decode_packet"](data)), flush=True)
    except ValueError as error:
        print(f"ERROR {error}", flush=True)


def main():
    decoder = load_decoder()
    mode = sys.argv[1] if len(sys.argv) > 1 else ""
    if mode == "hex":
        show(decoder, bytes.fromhex(sys.argv[2]))
    elif mode == "log":
        for line in open(sys.argv[2], encoding="ascii"):
            unit, address, data = line.split()
            registers = [int(data[i:i + 4], 16) for i in range(0, len(data), 4)]
            show(decoder, decoder["packet_from_registers"](registers))
    elif mode == "udp2":
        udp2(dict(zip(sys.argv[2::2], sys.argv[3::2])))
    elif mode == "log2":
        log2(sys.argv[2], sys.argv[3])
    elif mode == "udp":
        args = dict(zip(sys.argv[2::2], sys.argv[3::2]))
        count, lifetime = int(args.get("--count", "0")), float(args.get("--lifetime", "20"))
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        print(f"READY {sock.getsockname()[1]}", flush=True)
        deadline = time.monotonic() + lifetime
        received = 0
        while received < count and time.monotonic() < deadline:
            sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                data = sock.recv(2048)
            except socket.timeout:
                break
            received += 1
            show(decoder, data)
        print(f"DONE {received}", flush=True)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
