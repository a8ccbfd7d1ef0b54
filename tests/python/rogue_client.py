"""A rogue Zenoh client (the Python eclipse-zenoh package, not our code) against a secure
enclose deployment.

usage: rogue_client.py ENDPOINT SWARM no-credentials
       rogue_client.py ENDPOINT SWARM spoof USER PASSWORD PROBE_USER PROBE_PASSWORD

no-credentials: try to open a session without credentials; prints {"connected": bool, ...}.
spoof: as USER (agent 2), a malicious insider: fetch the manifest like any agent (so it has
the run's key); wait, on a probe session as PROBE_USER (the monitor, which may hear every
command), until agent 2 has answered tick 5 and five ticks past the first command of its
that the probe heard, so the run is under way; then put forged commands on agent 1's key
claiming to be agent 1, sealed with the run's key (velocity [123, 456], for the 200 ticks
after the newest seen: a world that heard them would apply them), and replay on its own
key agent 2's first genuine command, captured by the probe, and a tick-0 command of its
own sealing. The probe counts the forged ones that reach subscribers. Prints
{"sent_forged": N, "sent_replays": M, "probe_forged": K}.
Only the router's ACL stands between this client and agent 1's key. (Before agent 2's own
tick-0 answer, a tick-0 command sealed with agent 2's credentials is not a replay but agent
2's answer: whoever holds an agent's credentials is that agent. Hence the wait.)
"""

import hashlib
import json
import struct
import sys
import threading
import time

import zenoh

# The wire's schema version, read from the first genuine command the probe captures (the
# header's first varint), so that the forgeries are well-formed for this build's wire.
SCHEMA_VERSION = None
TAG_BYTES = 16


def varint(n):
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def read_varint(buf, i):
    shift, value = 0, 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if b < 0x80:
            return value, i
        shift += 7


def tick_of(command_bytes):
    """The tick of a command: the header's fourth varint (schema, sender variant, sender
    id, tick)."""
    i = 0
    for _ in range(3):
        _, i = read_varint(command_bytes, i)
    return read_varint(command_bytes, i)[0]


def run_key_of(manifest):
    """The manifest (postcard, not sealed): header, swarm (string), n_agents (varint),
    config_toml (string), run_key (16 bytes), in that order."""
    i = 0
    for _ in range(4):  # schema, sender (World = 0, no payload), tick, seq
        _, i = read_varint(manifest, i)
    for field in ("swarm", "n_agents", "config_toml"):
        value, i = read_varint(manifest, i)
        if field != "n_agents":
            i += value
    return bytes(manifest[i:i + 16])


def command(run_key, key_expr, sender, tick, seq, vx, vy):
    assert SCHEMA_VERSION is not None, "no genuine command captured yet"
    """Our wire format (postcard): header {schema u16, sender NodeId, tick u64, seq u64},
    velocity [f64; 2] little-endian (NodeId::Agent(k) is variant 1), no report (0), then the
    seal: keyed BLAKE2b-128 over the key expression, a zero byte and the body."""
    header = varint(SCHEMA_VERSION) + varint(1) + varint(sender) + varint(tick) + varint(seq)
    body = header + struct.pack("<dd", vx, vy) + b"\0"
    tag = hashlib.blake2b(key_expr.encode() + b"\0" + body, key=run_key, digest_size=TAG_BYTES)
    return body + tag.digest()


def config(endpoint, user=None, password=None):
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("connect/timeout_ms", "3000")
    conf.insert_json5("connect/exit_on_failure", "true")
    conf.insert_json5("scouting/multicast/enabled", "false")
    if user is not None:
        conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return conf


def main() -> int:
    endpoint, swarm, mode = sys.argv[1], sys.argv[2], sys.argv[3]
    if mode == "no-credentials":
        try:
            with zenoh.open(config(endpoint)) as s:
                # Opened: prove it by trying to hear something.
                print(json.dumps({"connected": True, "zid": str(s.zid())}))
        except Exception as e:  # zenoh raises a ZError
            print(json.dumps({"connected": False, "error": str(e)}))
        return 0
    user, password, probe_user, probe_password = sys.argv[4:8]
    forged_seen = []
    agent2 = {"first": None, "newest": -1}
    under_way = threading.Event()
    probe = zenoh.open(config(endpoint, probe_user, probe_password))

    def on_cmd(sample):
        payload = sample.payload.to_bytes()
        # A command is header, velocity, report, seal: the forged velocity sits inside.
        if struct.pack("<dd", 123.0, 456.0) in payload:
            forged_seen.append(len(payload))

    def on_agent2(sample):
        payload = bytes(sample.payload.to_bytes())
        if agent2["first"] is None:
            agent2["first"] = payload
            global SCHEMA_VERSION
            SCHEMA_VERSION = read_varint(payload, 0)[0]
        agent2["newest"] = max(agent2["newest"], tick_of(payload))
        # Five ticks past the captured one, so its replay is certainly older than agent
        # 2's newest (not a duplicate of it).
        if agent2["newest"] >= max(5, tick_of(agent2["first"]) + 5):
            under_way.set()

    probe.declare_subscriber(f"enclose/{swarm}/cmd/1", on_cmd)
    probe.declare_subscriber(f"enclose/{swarm}/cmd/2", on_agent2)
    rogue = zenoh.open(config(endpoint, user, password))
    run_key = None
    deadline = time.monotonic() + 30
    while run_key is None and time.monotonic() < deadline:
        for reply in rogue.get(f"enclose/{swarm}/manifest", timeout=1.0):
            if reply.ok is not None:
                run_key = run_key_of(reply.ok.payload.to_bytes())
        if run_key is None:
            time.sleep(0.1)
    if run_key is None:
        print(json.dumps({"error": "the rogue could not read the manifest"}))
        return 1
    if not under_way.wait(timeout=60):
        print(json.dumps({"error": f"agent 2 never answered tick 5 (newest {agent2['newest']})"}))
        return 1
    sent_forged = 0
    on1, on2 = f"enclose/{swarm}/cmd/1", f"enclose/{swarm}/cmd/2"
    now = agent2["newest"]
    for tick in range(now + 1, now + 201):
        rogue.put(on1, command(run_key, on1, 1, tick, tick, 123.0, 456.0))
        sent_forged += 1
    sent_replays = 0
    for replay in [agent2["first"]] * 5 + [command(run_key, on2, 2, 0, 0, 0.0, 0.0)] * 5:
        rogue.put(on2, replay)
        sent_replays += 1
    time.sleep(0.5)
    rogue.close()
    probe.close()
    print(json.dumps({
        "sent_forged": sent_forged,
        "sent_replays": sent_replays,
        "probe_forged": len(forged_seen),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
