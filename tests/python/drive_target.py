"""Drive an enclose run's external target from the Python Zenoh client.

usage: drive_target.py ENDPOINT SWARM

Connects as a Zenoh client to ENDPOINT and, once the world's liveliness token is there,
publishes target positions on enclose/SWARM/target as JSON, 200 a second, moving along
x = 0.5 + 0.002 i, y = 0.3 (alternately as [x, y] and as {"x": x, "y": y}), plus a few
malformed ones, until the world's token goes. Prints one JSON line:
{"sent": [[x, y], ...], "malformed": N}.
"""

import json
import sys
import threading
import time

import zenoh


def main() -> int:
    endpoint, swarm = sys.argv[1], sys.argv[2]
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("connect/timeout_ms", "-1")
    conf.insert_json5("scouting/multicast/enabled", "false")
    world_up = threading.Event()
    world_gone = threading.Event()

    def on_world(sample):
        if sample.kind == zenoh.SampleKind.PUT:
            world_up.set()
        else:
            world_gone.set()

    sent = []
    malformed = 0
    with zenoh.open(conf) as session:
        session.liveliness().declare_subscriber(
            f"enclose/{swarm}/alive/world/0", on_world, history=True
        )
        if not world_up.wait(60):
            print("the world never came up", file=sys.stderr)
            return 1
        pub = session.declare_publisher(
            f"enclose/{swarm}/target", encoding=zenoh.Encoding.APPLICATION_JSON
        )
        i = 0
        while not world_gone.is_set() and i < 20000:
            x, y = round(0.5 + 0.002 * i, 6), 0.3
            pub.put(json.dumps([x, y] if i % 2 == 0 else {"x": x, "y": y}))
            sent.append([x, y])
            if i % 50 == 25:
                # Not a position: the world must count it and keep the last good one.
                for bad in ("[1.0]", '{"x": 1.0}', "not json", "[1e999, 0]"):
                    pub.put(bad)
                    malformed += 1
            i += 1
            time.sleep(0.005)
    print(json.dumps({"sent": sent, "malformed": malformed}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
