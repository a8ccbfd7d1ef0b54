"""A reference enclose agent in Python: what a researcher would write instead of enclose-agent.

usage: agent.py --id K --swarm NAME --connect ENDPOINT

Speaks enclose's wire format (postcard, core/src/wire/, decoded and encoded by hand below, each
message sealed with the run's key from the manifest) and
runs the same law as enclose-agent's `fixed` law (Controller 1, eq. 17) with numpy. It joins
like enclose-agent does (subscribe to its observation key, fetch the manifest, declare its
liveliness token), answers every observation with a command and a telemetry message, and
leaves after the last tick. It does not normalise (the benchmark's configs use metric
sensing) and runs only the `fixed` law. Benchmark only, not part of the product.
"""

import argparse
import hashlib
import hmac
import json
import math
import struct
import sys
import time
import tomllib

import numpy as np
import zenoh

SCHEMA_VERSION = 2
SCHEMA_NAME = "enclose.postcard.v2"
WORLD, AGENT = 0, 1  # NodeId variants
TAG_BYTES = 16


# --- The seal: every message but the manifest ends with a keyed BLAKE2b tag over the key
# expression it is published on and its body (core/src/wire/seal.rs).

def tag(run_key, key_expr, body):
    return hashlib.blake2b(key_expr.encode() + b"\0" + body, key=run_key, digest_size=TAG_BYTES).digest()


def open_sealed(run_key, key_expr, buf):
    if len(buf) < TAG_BYTES:
        raise ValueError("too short for a sealed message")
    body, t = buf[:-TAG_BYTES], buf[-TAG_BYTES:]
    if not hmac.compare_digest(tag(run_key, key_expr, body), t):
        raise ValueError("the tag does not match")
    return body


def seal(run_key, key_expr, body):
    return bytes(body) + tag(run_key, key_expr, bytes(body))


# --- postcard, by hand: varints for integers, f64 little-endian, length-prefixed sequences.

def read_varint(buf, i):
    shift, value = 0, 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if b < 0x80:
            return value, i
        shift += 7
        if shift > 63:
            raise ValueError("varint too long")


def write_varint(out, value):
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)


def read_header(buf):
    schema, i = read_varint(buf, 0)
    if schema != SCHEMA_VERSION:
        raise ValueError(f"schema {schema}")
    sender, i = read_varint(buf, i)
    if sender == AGENT:
        _, i = read_varint(buf, i)
    tick, i = read_varint(buf, i)
    seq, i = read_varint(buf, i)
    return sender, tick, seq, i


def write_header(out, agent_id, tick, seq):
    write_varint(out, SCHEMA_VERSION)
    write_varint(out, AGENT)
    write_varint(out, agent_id)
    write_varint(out, tick)
    write_varint(out, seq)


def decode_observation(buf, n):
    sender, tick, _, i = read_header(buf)
    if sender != WORLD:
        raise ValueError("observation not from the world")
    count, i = read_varint(buf, i)
    if count != n:
        raise ValueError(f"{count} agents, expected {n}")
    agents = np.frombuffer(buf, dtype="<f8", count=2 * n, offset=i).reshape(n, 2)
    i += 16 * n
    target = np.frombuffer(buf, dtype="<f8", count=2, offset=i)
    i += 16
    last = buf[i] == 1
    if i + 1 != len(buf):
        raise ValueError("trailing bytes")
    if not (np.isfinite(agents).all() and np.isfinite(target).all()):
        raise ValueError("not finite")
    return tick, agents, target, last


def read_string(buf, i):
    length, i = read_varint(buf, i)
    return bytes(buf[i:i + length]).decode("utf-8"), i + length


def decode_manifest(buf):
    _, _, _, i = read_header(buf)
    _swarm, i = read_string(buf, i)
    n_agents, i = read_varint(buf, i)
    config, i = read_string(buf, i)
    run_key = bytes(buf[i:i + 16])
    if len(run_key) != 16 or i + 16 != len(buf):
        raise ValueError("bad manifest")
    return n_agents, tomllib.loads(config), run_key


# --- The law: pattern fit in O(N) (eq. 8, 9, 11) and Controller 1 (eq. 17).

class Brain:
    def __init__(self, agent_id, config):
        pattern = np.array(config["swarm"]["pattern"], dtype=float)
        self.k = agent_id
        self.c = pattern - pattern.mean(axis=0)
        self.c_perp = np.stack([-self.c[:, 1], self.c[:, 0]], axis=1)
        self.two_n = 2.0 * (len(pattern) + 1)
        self.c_s = self.two_n * float((self.c ** 2).sum())
        self.gain = float(config["swarm"]["gain"])
        if config["swarm"].get("law", "fixed") != "fixed":
            raise SystemExit("the Python reference agent runs only the `fixed` law")

    def respond(self, agents, target):
        d = agents - agents.mean(axis=0)
        p = self.two_n * float((d * self.c).sum())
        p_perp = self.two_n * float((d * self.c_perp).sum())
        alpha, s_o = math.atan2(p_perp, p), math.hypot(p, p_perp) / self.c_s
        ca, sa = math.cos(alpha), math.sin(alpha)
        cx, cy = self.c[self.k]
        ux = self.gain * (target[0] + s_o * (ca * cx - sa * cy))
        uy = self.gain * (target[1] + s_o * (sa * cx + ca * cy))
        return ux, uy, alpha, s_o


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--id", type=int, required=True)
    ap.add_argument("--swarm", default="default")
    ap.add_argument("--connect", action="append", default=[])
    ap.add_argument("--mode", default="client")
    args = ap.parse_args()
    prefix = f"enclose/{args.swarm}"
    k = args.id

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(args.mode))
    conf.insert_json5("connect/endpoints", json.dumps(args.connect or ["tcp/127.0.0.1:7447"]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("connect/timeout_ms", "30000")
    with zenoh.open(conf) as session:
        # The newest observation is the only one that matters.
        obs_key, cmd_key, tel_key = f"{prefix}/obs/{k}", f"{prefix}/cmd/{k}", f"{prefix}/telemetry/{k}"
        obs_sub = session.declare_subscriber(obs_key, zenoh.handlers.RingChannel(1))
        deadline = time.monotonic() + 60
        manifest = None
        while manifest is None:
            for reply in session.get(f"{prefix}/manifest", timeout=1.0):
                if reply.ok is not None:
                    manifest = decode_manifest(reply.ok.payload.to_bytes())
            if manifest is None:
                if time.monotonic() > deadline:
                    raise SystemExit("no manifest within 60 s")
                time.sleep(0.1)
        n, config, run_key = manifest
        brain = Brain(k, config)
        realtime = config.get("clock", {}).get("mode", "lockstep") == "realtime"
        encoding = zenoh.Encoding.APPLICATION_OCTET_STREAM.with_schema(SCHEMA_NAME)
        cmd_pub = session.declare_publisher(
            f"{prefix}/cmd/{k}",
            encoding=encoding,
            congestion_control=zenoh.CongestionControl.DROP if realtime else zenoh.CongestionControl.BLOCK,
            priority=zenoh.Priority.REAL_TIME if realtime else zenoh.Priority.DATA_HIGH,
            express=True,
        )
        tel_pub = session.declare_publisher(
            f"{prefix}/telemetry/{k}",
            encoding=encoding,
            congestion_control=zenoh.CongestionControl.DROP,
        )
        token = session.liveliness().declare_token(f"{prefix}/alive/agent/{k}")
        seq, rejected, last_tick = 0, 0, -1
        while True:
            sample = obs_sub.recv()
            try:
                body = open_sealed(run_key, obs_key, sample.payload.to_bytes())
                tick, agents, target, last = decode_observation(body, n)
            except (ValueError, IndexError) as e:
                rejected += 1
                print(f"agent {k}: dropped an observation: {e}", file=sys.stderr)
                continue
            if tick <= last_tick:
                rejected += 1
                continue
            last_tick = tick
            ux, uy, alpha, s_o = brain.respond(agents, target)
            out = bytearray()
            write_header(out, k, tick, seq)
            out += struct.pack("<dd", ux, uy)
            cmd_pub.put(seal(run_key, cmd_key, out))
            tel = bytearray()
            write_header(tel, k, tick, seq)
            tel += struct.pack("<dd", alpha, s_o)
            write_varint(tel, rejected)
            write_varint(tel, 0)
            tel_pub.put(seal(run_key, tel_key, tel))
            seq += 1
            if last:
                break
        token.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
