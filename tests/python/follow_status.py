"""Follow an enclose run's monitor status with the Python Zenoh client.

usage: follow_status.py ENDPOINT KEY TIMEOUT_SECS

Connects as a Zenoh client to ENDPOINT, subscribes to KEY, and collects the JSON status
messages until one says the run is complete (or TIMEOUT_SECS pass). Prints one JSON line:
{"count": N, "encodings": [...], "all_hold_every_time": bool, "first": {...}, "last": {...}}.
"""

import json
import sys
import threading

import zenoh


def main() -> int:
    endpoint, key, timeout = sys.argv[1], sys.argv[2], float(sys.argv[3])
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    messages = []
    encodings = set()
    done = threading.Event()

    def on_sample(sample):
        encodings.add(str(sample.encoding))
        status = json.loads(sample.payload.to_string())
        messages.append(status)
        if status.get("complete"):
            done.set()

    with zenoh.open(conf) as session:
        session.declare_subscriber(key, on_sample)
        print("subscribed", file=sys.stderr, flush=True)
        done.wait(timeout)
    print(json.dumps({
        "count": len(messages),
        "encodings": sorted(encodings),
        "all_hold_every_time": all(m.get("all_hold") for m in messages),
        "first": messages[0] if messages else None,
        "last": messages[-1] if messages else None,
    }))
    return 0 if messages else 1


if __name__ == "__main__":
    sys.exit(main())
