#!/usr/bin/env python3
"""A Foxglove WebSocket client for the live-view test (independent of the server's code).

    python3 tests/live_client.py ws://HOST:PORT --topic /plant/truth --messages N [--timeout S]

Connects offering the subprotocol `foxglove.websocket.v1` (as Foxglove's ws-protocol client
does), reads `serverInfo` and `advertise`, subscribes to TOPIC, and decodes N binary message
frames (opcode 1, subscription id u32 LE, log time u64 LE, JSON payload), validating each
against the JSON Schema the server advertised. Prints "N messages on TOPIC, all valid" and exits
0, or says what failed and exits 1.
"""

import argparse
import json
import struct
import sys
import time

from jsonschema.validators import validator_for
from websockets.sync.client import connect


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("uri")
    ap.add_argument("--topic", default="/plant/truth")
    ap.add_argument("--messages", type=int, default=100)
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()
    deadline = time.monotonic() + args.timeout
    with connect(args.uri, subprotocols=["foxglove.websocket.v1"], open_timeout=args.timeout,
                 max_size=None) as ws:
        if ws.subprotocol != "foxglove.websocket.v1":
            print(f"FAILED: negotiated subprotocol {ws.subprotocol!r}")
            return 1
        info = json.loads(ws.recv(timeout=args.timeout))
        if info.get("op") != "serverInfo":
            print(f"FAILED: first message is {info.get('op')!r}, expected serverInfo")
            return 1
        adv = json.loads(ws.recv(timeout=args.timeout))
        if adv.get("op") != "advertise":
            print(f"FAILED: second message is {adv.get('op')!r}, expected advertise")
            return 1
        channel = next((c for c in adv["channels"] if c["topic"] == args.topic), None)
        if channel is None:
            print(f"FAILED: {args.topic} not advertised")
            return 1
        schema = json.loads(channel["schema"])
        validator = validator_for(schema)(schema)
        ws.send(json.dumps({"op": "subscribe",
                            "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
        got, last_time = 0, -1
        while got < args.messages:
            left = deadline - time.monotonic()
            if left <= 0:
                print(f"FAILED: {got} of {args.messages} messages within {args.timeout} s")
                return 1
            frame = ws.recv(timeout=left)
            if isinstance(frame, str):
                continue
            opcode, sub, log_time = struct.unpack_from("<BIQ", frame)
            if opcode != 1 or sub != 7:
                print(f"FAILED: frame opcode {opcode}, subscription {sub}")
                return 1
            if log_time < last_time:
                print(f"FAILED: log time goes back ({log_time} after {last_time})")
                return 1
            last_time = log_time
            value = json.loads(frame[13:])
            errors = list(validator.iter_errors(value))
            if errors:
                print(f"FAILED: message {got + 1}: {errors[0].message}")
                return 1
            got += 1
    print(f"{got} messages on {args.topic}, all valid")
    return 0


if __name__ == "__main__":
    sys.exit(main())
