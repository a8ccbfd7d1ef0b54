"""Capture one message of every type off the wire of a real run, for docs/wire.md.

usage: capture_wire_examples.py ENDPOINT SWARM OUT.json

Joins like any client (eclipse-zenoh, nothing of ours): queries the manifest, subscribes to
agent 0's observations and commands (which carry its telemetry) and to the state (which
relays it), and keeps, of each, the message of tick 1 exactly as it crossed the wire. Writes {"manifest": HEX, "messages":
[{"type", "key_expr", "hex"}]}. Start it before the run's agents (the run waits for them).
"""

import json
import sys
import threading
import time

import zenoh


def varint(buf, i):
    shift, value = 0, 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if b < 0x80:
            return value, i
        shift += 7


def tick_of(buf):
    _, i = varint(buf, 0)  # schema
    sender, i = varint(buf, i)
    if sender == 1:  # Agent(k): the id follows
        _, i = varint(buf, i)
    tick, _ = varint(buf, i)
    return tick


def main():
    endpoint, swarm, out = sys.argv[1], sys.argv[2], sys.argv[3]
    prefix = f"enclose/{swarm}"
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/timeout_ms", "30000")
    keys = {
        "observation": f"{prefix}/obs/0",
        "command": f"{prefix}/cmd/0",
        "state": f"{prefix}/state",
    }
    got = {}
    done = threading.Event()

    def keep(kind):
        def on(sample):
            payload = sample.payload.to_bytes()
            if tick_of(payload) == 1 and kind not in got:
                got[kind] = {"type": kind, "key_expr": str(sample.key_expr), "hex": payload.hex()}
                if len(got) == len(keys):
                    done.set()
        return on

    with zenoh.open(conf) as session:
        subs = [session.declare_subscriber(k, keep(kind)) for kind, k in keys.items()]
        manifest = None
        deadline = time.monotonic() + 30
        while manifest is None and time.monotonic() < deadline:
            for reply in session.get(f"{prefix}/manifest", timeout=1.0):
                if reply.ok is not None:
                    manifest = reply.ok.payload.to_bytes()
            if manifest is None:
                time.sleep(0.1)
        if not done.wait(60) or manifest is None:
            print(f"captured only {sorted(got)}", file=sys.stderr)
            return 1
        del subs
    with open(out, "w") as f:
        json.dump({"manifest": manifest.hex(), "messages": [got[k] for k in keys]}, f, indent=2)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
