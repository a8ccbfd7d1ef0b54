"""A client holding one agent's credentials (the Python eclipse-zenoh package, not our code)
tries to forge the presence of other processes of a secure enclose deployment.

usage: forge_presence.py ENDPOINT SWARM USER PASSWORD K PROBE_USER PROBE_PASSWORD
                         QUERY_USER QUERY_PASSWORD

As USER (agent K), declare the liveliness tokens of agent K - 1, of the world and of the
monitor, then its own (alive/agent/K). A probe session as PROBE_USER (the monitor, which may
hear every token) subscribes to the swarm's tokens with history before any is declared. Once
the probe has heard the rogue's own token (declared last, on the same session: anything the
router let through before it has been forwarded by then), the probe also queries every
token. Prints {"own": KEY, "forged": [KEYS], "heard": [KEYS], "queried": [KEYS]}; exits 1
if the probe never heard the rogue's own token (the test would prove nothing).
"""

import json
import sys
import threading

import zenoh

# The client config of the other rogue client beside this file (same folder, so importable).
from rogue_client import config


def main() -> int:
    endpoint, swarm, user, password, k, probe_user, probe_password = sys.argv[1:8]
    query_user, query_password = sys.argv[8:10]
    k = int(k)
    prefix = f"enclose/{swarm}/alive"
    own = f"{prefix}/agent/{k}"
    forged = [f"{prefix}/agent/{k - 1}", f"{prefix}/world/0", f"{prefix}/monitor/0"]
    heard = []
    own_heard = threading.Event()

    def on_token(sample):
        if sample.kind == zenoh.SampleKind.PUT:
            key = str(sample.key_expr)
            heard.append(key)
            if key == own:
                own_heard.set()

    with zenoh.open(config(endpoint, probe_user, probe_password)) as probe:
        probe.liveliness().declare_subscriber(f"{prefix}/*/*", on_token, history=True)
        with zenoh.open(config(endpoint, user, password)) as rogue:
            tokens = [rogue.liveliness().declare_token(key) for key in forged]
            tokens.append(rogue.liveliness().declare_token(own))
            if not own_heard.wait(30):
                print(json.dumps({"own": own, "heard": heard, "error": "own token never heard"}))
                return 1
            with zenoh.open(config(endpoint, query_user, query_password)) as asker:
                queried = [
                    str(reply.ok.key_expr)
                    for reply in asker.liveliness().get(f"{prefix}/*/*", timeout=5)
                    if reply.ok is not None
                ]
            print(json.dumps({"own": own, "forged": forged, "heard": heard, "queried": queried}))
            del tokens
    return 0


if __name__ == "__main__":
    sys.exit(main())
