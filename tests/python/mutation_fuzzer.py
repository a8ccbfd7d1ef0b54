"""A mutation fuzzer that knows nothing of enclose but its key names: it captures real
payloads off the wire (observations, commands, state) with the Python
eclipse-zenoh package and publishes mutated copies as fast as it can on the same keys, or
moved to another agent's key.

usage: mutation_fuzzer.py ENDPOINT SWARM N_AGENTS SECONDS MAX_MESSAGES [STOP_AT_TICK]

With STOP_AT_TICK it also stops once it has heard that many genuine states (one per tick in
lockstep), so that a run faster than SECONDS still hears every message it sent before it ends.

Mutations: bits flipped, bytes set, cut short, extended, a huge varint spliced in, and a
genuine payload moved to another agent's key of the same kind. A mutation that gives back
the genuine bytes on the genuine key is drawn again (that would be a replay, not garbage).
Prints {"sent": N, "by_kind": {"obs": [per agent], "cmd": [...],
"state": S}, "seconds": T}.
"""

import json
import random
import sys
import threading
import time

import zenoh


def config(endpoint):
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    return conf


def mutate(rng, payload):
    b = bytearray(payload)
    how = rng.randrange(5)
    if how == 0:
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif how == 1:
        for _ in range(rng.randint(1, 3)):
            b[rng.randrange(len(b))] = rng.randrange(256)
    elif how == 2:
        b = b[: rng.randrange(len(b))]
    elif how == 3:
        b += bytes(rng.randrange(256) for _ in range(rng.randint(1, 32)))
    else:
        at = rng.randrange(len(b))
        b[at:at + rng.randint(0, 4)] = b"\xff" * rng.randint(5, 9) + bytes([rng.randint(1, 0x7F)])
    return bytes(b)


def main():
    endpoint, swarm = sys.argv[1], sys.argv[2]
    n, seconds, max_messages = int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
    stop_at_tick = int(sys.argv[6]) if len(sys.argv) > 6 else None
    prefix = f"enclose/{swarm}"
    keys = {("obs", k): f"{prefix}/obs/{k}" for k in range(n)}
    keys.update({("cmd", k): f"{prefix}/cmd/{k}" for k in range(n)})
    keys[("state", 0)] = f"{prefix}/state"
    by_key = {v: k for k, v in keys.items()}
    captured = {}
    lock = threading.Lock()
    mine = set()
    genuine_states = [0]

    def on_sample(sample):
        key = str(sample.key_expr)
        payload = sample.payload.to_bytes()
        with lock:
            # Our own messages come back to us: keep only what we did not send.
            if payload in mine:
                return
            if key in by_key:
                captured[by_key[key]] = payload
                if by_key[key][0] == "state":
                    genuine_states[0] += 1

    rng = random.Random(7)
    with zenoh.open(config(endpoint)) as session:
        subs = [session.declare_subscriber(f"{prefix}/{kind}/*", on_sample) for kind in ("obs", "cmd")]
        subs.append(session.declare_subscriber(f"{prefix}/state", on_sample))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            with lock:
                if len(captured) == len(keys):
                    break
            time.sleep(0.01)
        else:
            print(json.dumps({"error": f"captured only {len(captured)} of {len(keys)} keys"}))
            return 1
        # Block, not drop, when the queues are full: every message counted as sent must reach
        # its receiver, which must count it as rejected (on a loaded machine a dropping
        # publisher lost hundreds of the 24 000, and the counts no longer matched).
        pubs = {
            key: session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            for key in keys.values()
        }
        sent = 0
        by_kind = {"obs": [0] * n, "cmd": [0] * n, "state": 0}
        started = time.monotonic()
        while sent < max_messages and time.monotonic() - started < seconds:
            with lock:
                if stop_at_tick is not None and genuine_states[0] >= stop_at_tick:
                    break
                (kind, k), payload = rng.choice(list(captured.items()))
            if rng.random() < 0.1 and kind != "state" and n > 1:
                target = (kind, (k + rng.randint(1, n - 1)) % n)
                bytes_out = payload
            else:
                target = (kind, k)
                bytes_out = mutate(rng, payload)
                if bytes_out == payload:
                    continue
            with lock:
                if len(mine) < 1_000_000:
                    mine.add(bytes_out)
            pubs[keys[target]].put(bytes_out)
            sent += 1
            if target[0] == "state":
                by_kind["state"] += 1
            else:
                by_kind[target[0]][target[1]] += 1
        elapsed = time.monotonic() - started
        for s in subs:
            s.undeclare()
    print(json.dumps({"sent": sent, "by_kind": by_kind, "seconds": elapsed}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
