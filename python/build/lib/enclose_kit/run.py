"""Joining a run (docs/wire.md, "Joining a run"): a Zenoh session, the world's liveliness
token, the manifest, and what the run's config says."""

from __future__ import annotations

import json
import math
import time
import tomllib
from dataclasses import dataclass

import zenoh

from .wire import Limits, WireError, decode_manifest

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


class JoinError(RuntimeError):
    """The run could not be joined, and why."""


def session(connect: list[str] | None = None, timeout_s: float = 60.0) -> zenoh.Session:
    """A client session to `connect` (default tcp/127.0.0.1:7447), no scouting."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps(connect or [DEFAULT_ENDPOINT]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("connect/timeout_ms", str(int(timeout_s * 1000)))
    return zenoh.open(conf)


@dataclass
class Run:
    """A run joined: its keys, its key, its config."""

    swarm: str
    prefix: str
    n_agents: int
    run_key: bytes
    config: dict
    limits: Limits

    @property
    def gain(self) -> float:
        """K_c, 1/s."""
        return float(self.config["swarm"]["gain"])

    @property
    def law(self) -> str:
        return self.config["swarm"].get("law", "fixed")

    @property
    def realtime(self) -> bool:
        return self.config.get("clock", {}).get("mode", "lockstep") == "realtime"

    @property
    def normalise(self) -> tuple[int, int] | None:
        pair = self.config["swarm"].get("normalise")
        return tuple(pair) if pair else None

    def pattern_offsets(self) -> list[tuple[float, float]]:
        """c_i: the prescribed pattern centred on the target's place (its centroid)."""
        p = [tuple(map(float, q)) for q in self.config["swarm"]["pattern"]]
        mx = sum(q[0] for q in p) / len(p)
        my = sum(q[1] for q in p) / len(p)
        return [(x - mx, y - my) for x, y in p]

    def key(self, what: str, k: int | None = None) -> str:
        return f"{self.prefix}/{what}" if k is None else f"{self.prefix}/{what}/{k}"


def join(s: zenoh.Session, swarm: str, timeout_s: float = 60.0) -> Run:
    """Wait for the world's token, then fetch the manifest (every reply must agree)."""
    prefix = f"enclose/{swarm}"
    deadline = time.monotonic() + timeout_s
    world = s.liveliness().declare_subscriber(f"{prefix}/alive/world/0", history=True)
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise JoinError(f"no world on swarm `{swarm}` within {timeout_s} s")
            sample = world.recv_timeout(left) if hasattr(world, "recv_timeout") else world.recv()
            if sample is not None and sample.kind == zenoh.SampleKind.PUT:
                break
    finally:
        world.undeclare()
    while time.monotonic() < deadline:
        found = None
        for reply in s.get(f"{prefix}/manifest", target=zenoh.QueryTarget.ALL,
                           consolidation=zenoh.ConsolidationMode.NONE, timeout=1.0):
            if reply.ok is None:
                continue
            try:
                m = decode_manifest(reply.ok.payload.to_bytes())
            except WireError:
                continue
            if found is not None and (found.run_key, found.config_toml) != (m.run_key, m.config_toml):
                raise JoinError(f"two worlds answer on swarm `{swarm}`: give each run its own swarm name")
            found = found or m
        if found is not None:
            config = tomllib.loads(found.config_toml)
            steps = int(config.get("clock", {}).get("steps", 1000))
            return Run(swarm, prefix, found.n_agents, found.run_key, config, Limits(found.n_agents, steps))
        time.sleep(0.1)
    raise JoinError(f"no manifest on {prefix}/manifest within {timeout_s} s")


def fit(offsets, agents) -> tuple[float, float]:
    """The optimal angle alpha_o (eq. 9) and scale s_o (eq. 11-12) of the team, in O(N):
    P = 2N sum_i d_i . c_i, P_perp = 2N sum_i d_i . A c_i with d the positions centred,
    c_s = 2N sum_i |c_i|^2 (N = agents + 1, the target's c is 0)."""
    n = len(agents)
    mx = sum(q[0] for q in agents) / n
    my = sum(q[1] for q in agents) / n
    two_n = 2.0 * (n + 1)
    dot = dot_perp = 0.0
    for (x, y), (cx, cy) in zip(agents, offsets):
        dx, dy = x - mx, y - my
        dot += dx * cx + dy * cy
        dot_perp += dx * -cy + dy * cx
    p, p_perp = two_n * dot, two_n * dot_perp
    c_s = two_n * sum(cx * cx + cy * cy for cx, cy in offsets)
    s_o = math.hypot(p, p_perp) / c_s
    if not (math.isfinite(s_o) and s_o > 0.0):
        raise ValueError("degenerate configuration: no optimal scale")
    return math.atan2(p_perp, p), s_o
