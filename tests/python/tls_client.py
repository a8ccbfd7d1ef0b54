"""A Zenoh client (Python eclipse-zenoh, not our code) trying a mutual-TLS router (tls/ or quic/).

usage: tls_client.py ENDPOINT CA_PEM CERT_PEM|- KEY_PEM|- USER|- PASSWORD|-

Trusts the router with CA_PEM; presents CERT_PEM/KEY_PEM as its own certificate unless `-`;
authenticates as USER/PASSWORD unless `-`. Prints {"connected": bool, "error": str}.
"""

import json
import sys

import zenoh


def main():
    endpoint, ca, cert, key, user, password = sys.argv[1:7]
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("connect/timeout_ms", "3000")
    conf.insert_json5("connect/exit_on_failure", "true")
    conf.insert_json5("scouting/multicast/enabled", "false")
    if endpoint.startswith(("tls/", "quic/")):
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(ca))
        if cert != "-":
            conf.insert_json5("transport/link/tls/enable_mtls", "true")
            conf.insert_json5("transport/link/tls/connect_certificate", json.dumps(cert))
            conf.insert_json5("transport/link/tls/connect_private_key", json.dumps(key))
    if user != "-":
        conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    try:
        with zenoh.open(conf):
            print(json.dumps({"connected": True, "error": None}))
    except Exception as e:  # zenoh raises a ZError
        print(json.dumps({"connected": False, "error": str(e)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
