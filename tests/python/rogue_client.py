"""A rogue Zenoh client (the Python eclipse-zenoh package, not our code) against a secure
enclose deployment.

usage: rogue_client.py ENDPOINT SWARM no-credentials
       rogue_client.py ENDPOINT SWARM spoof USER PASSWORD PROBE_USER PROBE_PASSWORD

no-credentials: try to open a session without credentials; prints {"connected": bool, ...}.
spoof: as USER (agent 2), put forged commands on agent 1's key claiming to be agent 1
(velocity [123, 456], future ticks) and replay an old command on its own key (tick 0);
a probe session as PROBE_USER (the monitor, which may hear every command) counts the forged
ones that reach subscribers. Prints {"sent_forged": N, "sent_replays": M, "probe_forged": K}.
"""

import json
import struct
import sys
import threading
import time

import zenoh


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


def command(sender, tick, seq, vx, vy):
    """Our wire format (postcard): header {schema u16, sender NodeId, tick u64, seq u64},
    velocity [f64; 2] little-endian. NodeId::Agent(k) is variant 1."""
    header = varint(1) + varint(1) + varint(sender) + varint(tick) + varint(seq)
    return header + struct.pack("<dd", vx, vy)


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
    probe = zenoh.open(config(endpoint, probe_user, probe_password))

    def on_cmd(sample):
        payload = sample.payload.to_bytes()
        if payload.endswith(struct.pack("<dd", 123.0, 456.0)):
            forged_seen.append(len(payload))

    probe.declare_subscriber(f"enclose/{swarm}/cmd/1", on_cmd)
    rogue = zenoh.open(config(endpoint, user, password))
    time.sleep(1.0)  # let the run get under way
    sent_forged = 0
    # Future ticks: a realtime world would take them as agent 1's newest command.
    for i in range(200):
        tick = 1_000_000 + i
        rogue.put(f"enclose/{swarm}/cmd/1", command(1, tick, tick, 123.0, 456.0))
        sent_forged += 1
    sent_replays = 0
    for i in range(5):
        rogue.put(f"enclose/{swarm}/cmd/2", command(2, 0, 0, 0.0, 0.0))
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
