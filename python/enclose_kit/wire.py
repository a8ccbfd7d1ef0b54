"""The wire of enclose, schema version 6, written from docs/wire.md (not generated from the
Rust code): postcard's byte layout, the seal, and the checks a receiver makes, in the order
the spec gives them.

Every decode_* function returns a message or raises WireError; every encode_* function
refuses to write a message that a receiver would reject (a NaN, a wrong length).
"""

from __future__ import annotations

import hashlib
import hmac
import math
import struct
from dataclasses import dataclass, field

SCHEMA_VERSION = 6
SCHEMA_NAME = "enclose.postcard.v6"
ENCODING = "application/octet-stream;" + SCHEMA_NAME
MAX_MESSAGE_BYTES = 1 << 20
TAG_BYTES = 16

WORLD, AGENT, MONITOR = 0, 1, 2  # NodeId variants

_U16, _U32, _U64 = (1 << 16) - 1, (1 << 32) - 1, (1 << 64) - 1
_MAX_VARINT_BYTES = {_U16: 3, _U32: 5, _U64: 10}

# A state relays at most this many telemetry entries per agent of the run.
RELAYED_PER_AGENT = 2


class WireError(ValueError):
    """A message a receiver must reject, and why."""


@dataclass(frozen=True)
class Limits:
    """What a message is validated against: the run's agents and its last tick."""

    n_agents: int
    steps: int


@dataclass
class Header:
    schema: int
    sender: int  # WORLD, AGENT or MONITOR
    agent: int | None  # the id, for AGENT
    tick: int
    seq: int


@dataclass
class Observation:
    """What agent k senses. `agents` holds every agent in id order when `seen` is None; with a
    partial view (`[sensing] range`, `k_nearest`, `fov_deg`) entry i is agent `seen[i]`."""

    header: Header
    agents: list[tuple[float, float]]
    seen: list[int] | None
    target: tuple[float, float]
    last: bool


@dataclass
class Report:
    """What an agent made of the observation it answers, carried in its command. The kit
    does not run failover: its agents' `exclusions` are always empty."""

    alpha_o: float
    s_o: float
    rejected: int
    degenerate: int
    exclusions: list[tuple[int, int]] = field(default_factory=list)  # (agent, tick)


@dataclass
class Command:
    header: Header
    velocity: tuple[float, float]
    report: Report | None


@dataclass
class Telemetry:
    """One agent's report as the world relays it in the state, with the command's header."""

    header: Header
    alpha_o: float
    s_o: float
    rejected: int
    degenerate: int
    exclusions: list[tuple[int, int]]  # (agent, tick): whom the agent excluded, and when


@dataclass
class State:
    header: Header
    t: float
    target: tuple[float, float]
    agents: list[tuple[float, float]]
    velocities: list[tuple[float, float]]
    scales: list[float]
    frames: list[float]
    missed: list[int]
    command_age: list[int]
    rejected: int
    headings: list[float]
    saturated: list[int]
    telemetry: list[Telemetry]
    last: bool


@dataclass
class Manifest:
    header: Header
    swarm: str
    n_agents: int
    config_toml: str
    run_key: bytes = field(repr=False)


# --- The seal ---------------------------------------------------------------------------

def tag(run_key: bytes, key_expr: str, body: bytes) -> bytes:
    """Keyed BLAKE2b-128 over the key expression, a zero byte and the body."""
    return hashlib.blake2b(key_expr.encode() + b"\0" + body, key=run_key, digest_size=TAG_BYTES).digest()


# --- Reading ----------------------------------------------------------------------------

class _Reader:
    def __init__(self, buf: bytes):
        self.buf, self.i = buf, 0

    def _byte(self) -> int:
        if self.i >= len(self.buf):
            raise WireError("the message ends early")
        b = self.buf[self.i]
        self.i += 1
        return b

    def varint(self, limit: int) -> int:
        """An unsigned LEB128 varint of at most `limit`, in its shortest form."""
        start, value, shift = self.i, 0, 0
        for _ in range(_MAX_VARINT_BYTES[limit]):
            b = self._byte()
            value |= (b & 0x7F) << shift
            if b < 0x80:
                if value > limit:
                    raise WireError(f"varint {value} out of range")
                if self.i - start > 1 and b == 0:
                    raise WireError("not the canonical encoding (an overlong varint)")
                return value
            shift += 7
        raise WireError("varint too long")

    def f64(self) -> float:
        if self.i + 8 > len(self.buf):
            raise WireError("the message ends early")
        (v,) = struct.unpack_from("<d", self.buf, self.i)
        self.i += 8
        return v

    def point(self) -> tuple[float, float]:
        return (self.f64(), self.f64())

    def boolean(self) -> bool:
        b = self._byte()
        if b > 1:
            raise WireError(f"bool byte {b}")
        return b == 1

    def option(self, read):
        """postcard's Option: a 0 byte for None, a 1 byte then the value."""
        return read() if self.boolean() else None

    def length(self, element_bytes: int) -> int:
        n = self.varint(_U64)
        if n * element_bytes > len(self.buf) - self.i:
            raise WireError(f"a sequence of {n} does not fit in the message")
        return n

    def string(self) -> str:
        n = self.length(1)
        raw = self.buf[self.i:self.i + n]
        self.i += n
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise WireError(f"not UTF-8: {e}") from None

    def header(self) -> Header:
        schema = self.varint(_U16)
        sender = self.varint(_U32)
        if sender > MONITOR:
            raise WireError(f"unknown sender variant {sender}")
        agent = self.varint(_U32) if sender == AGENT else None
        return Header(schema, sender, agent, self.varint(_U64), self.varint(_U64))

    def exclusions(self) -> list[tuple[int, int]]:
        """A report's exclusions: a length, then (agent u32, tick u64) varints."""
        return [(self.varint(_U32), self.varint(_U64)) for _ in range(self.length(2))]

    def end(self):
        if self.i != len(self.buf):
            raise WireError(f"{len(self.buf) - self.i} trailing bytes after the message")


def _frame(buf: bytes):
    """Size, then the schema version read alone (spec steps 1 and 2)."""
    if len(buf) > MAX_MESSAGE_BYTES:
        raise WireError(f"message of {len(buf)} bytes is over the limit of {MAX_MESSAGE_BYTES}")
    r = _Reader(buf)
    try:
        value, shift = 0, 0
        for _ in range(3):
            b = r._byte()
            value |= (b & 0x7F) << shift
            if b < 0x80:
                break
            shift += 7
        else:
            raise WireError("varint too long")
    except WireError as e:
        raise WireError(f"malformed: {e}") from None
    if value > _U16:
        raise WireError("malformed: the schema version is out of range")
    if value != SCHEMA_VERSION:
        raise WireError(f"schema version {value}, expected {SCHEMA_VERSION}")


def _unseal(buf: bytes, run_key: bytes, key_expr: str) -> bytes:
    """Spec step 3: the body, if the tag matches."""
    _frame(buf)
    if len(buf) < TAG_BYTES:
        raise WireError(f"{len(buf)} bytes is too short for a sealed message")
    body, t = buf[:-TAG_BYTES], buf[-TAG_BYTES:]
    if not hmac.compare_digest(tag(run_key, key_expr, body), t):
        raise WireError("the tag does not match: altered, moved from another key, or not from this run")
    return body


# --- Validation (spec step 5) -----------------------------------------------------------

def _finite(name: str, values) -> None:
    if not all(math.isfinite(v) for v in values):
        raise WireError(f"field `{name}` is not finite")


def _flat(points):
    return [v for p in points for v in p]


def _length(name: str, got: int, expected: int) -> None:
    if got != expected:
        raise WireError(f"field `{name}` has {got} entries, expected {expected}")


def _from_world(h: Header) -> None:
    if h.sender != WORLD:
        raise WireError("the sender is not the world")


def _from_agent(h: Header, limits: Limits) -> None:
    if h.sender != AGENT or h.agent >= limits.n_agents:
        raise WireError("the sender is not an agent of this run")


def _tick(h: Header, last: bool | None, limits: Limits) -> None:
    if h.tick > limits.steps:
        raise WireError(f"tick {h.tick} is after the run's last tick {limits.steps}")
    if last is not None and last != (h.tick == limits.steps):
        raise WireError(f"`last` is {last} on tick {h.tick}, but the run's last tick is {limits.steps}")


def _exclusions(name: str, exclusions, h: Header, limits: Limits) -> None:
    """At most one per agent, sorted by agent (so each once), ids in range, no tick after the
    report's."""
    n = limits.n_agents
    if len(exclusions) > n:
        raise WireError(f"field `{name}` has {len(exclusions)} entries, at most {n}")
    for i, (agent, tick) in enumerate(exclusions):
        if agent >= n:
            raise WireError(f"{name}: agent {agent} is not in the run")
        if tick > h.tick:
            raise WireError(f"{name}: agent {agent} excluded at tick {tick}, after the report's tick {h.tick}")
        if i > 0 and exclusions[i - 1][0] >= agent:
            raise WireError(f"{name}: not sorted by agent, each once")


# --- Decoders ---------------------------------------------------------------------------

def decode_observation(buf: bytes, run_key: bytes, key_expr: str, limits: Limits) -> Observation:
    r = _Reader(_unseal(buf, run_key, key_expr))
    h = r.header()
    agents = [r.point() for _ in range(r.length(16))]
    seen = r.option(lambda: [r.varint(_U32) for _ in range(r.length(1))])
    m = Observation(h, agents, seen, r.point(), r.boolean())
    r.end()
    _tick(h, m.last, limits)
    _from_world(h)
    if seen is None:
        _length("agents", len(agents), limits.n_agents)
    else:
        _length("seen", len(seen), len(agents))
        if any(a >= b for a, b in zip(seen, seen[1:])):
            raise WireError("seen: the ids must be strictly increasing")
        if any(j >= limits.n_agents for j in seen):
            raise WireError("seen: an id names an agent outside the run")
    _finite("agents", _flat(agents))
    _finite("target", m.target)
    return m


def decode_command(buf: bytes, run_key: bytes, key_expr: str, limits: Limits) -> Command:
    r = _Reader(_unseal(buf, run_key, key_expr))
    h = r.header()
    velocity = r.point()
    report = None
    if r.boolean():
        report = Report(r.f64(), r.f64(), r.varint(_U64), r.varint(_U64), r.exclusions())
    m = Command(h, velocity, report)
    r.end()
    _tick(h, None, limits)
    _from_agent(h, limits)
    _finite("velocity", m.velocity)
    if report is not None:
        _finite("report.alpha_o", [report.alpha_o])
        _finite("report.s_o", [report.s_o])
        _exclusions("exclusions", report.exclusions, h, limits)
    return m


def _telemetry(r: "_Reader", limits: Limits) -> Telemetry:
    """One relayed entry of a state, checked as the command it came in."""
    h = r.header()
    m = Telemetry(h, r.f64(), r.f64(), r.varint(_U64), r.varint(_U64), r.exclusions())
    _tick(h, None, limits)
    _from_agent(h, limits)
    _finite("telemetry.alpha_o", [m.alpha_o])
    _finite("telemetry.s_o", [m.s_o])
    _exclusions("telemetry.exclusions", m.exclusions, h, limits)
    return m


def decode_state(buf: bytes, run_key: bytes, key_expr: str, limits: Limits) -> State:
    r = _Reader(_unseal(buf, run_key, key_expr))
    h = r.header()
    t, target = r.f64(), r.point()
    agents = [r.point() for _ in range(r.length(16))]
    velocities = [r.point() for _ in range(r.length(16))]
    scales = [r.f64() for _ in range(r.length(8))]
    frames = [r.f64() for _ in range(r.length(8))]
    missed = [r.varint(_U32) for _ in range(r.length(1))]
    command_age = [r.varint(_U64) for _ in range(r.length(1))]
    rejected = r.varint(_U64)
    headings = [r.f64() for _ in range(r.length(8))]
    saturated = [r.varint(_U32) for _ in range(r.length(1))]
    relayed = r.length(24)  # an entry's shortest: a 5-byte header, 2 f64, 2 varints, no exclusion
    if relayed > RELAYED_PER_AGENT * limits.n_agents:
        raise WireError(f"field `telemetry` has {relayed} entries, at most "
                        f"{RELAYED_PER_AGENT * limits.n_agents}")
    telemetry = [_telemetry(r, limits) for _ in range(relayed)]
    m = State(h, t, target, agents, velocities, scales, frames, missed, command_age, rejected,
              headings, saturated, telemetry, r.boolean())
    r.end()
    _tick(h, m.last, limits)
    _from_world(h)
    n = limits.n_agents
    for name in ("agents", "velocities", "scales", "frames", "command_age"):
        _length(name, len(getattr(m, name)), n)
    _finite("t", [t])
    _finite("target", target)
    _finite("agents", _flat(agents))
    _finite("velocities", _flat(velocities))
    _finite("scales", scales)
    _finite("frames", frames)
    if headings:
        _length("headings", len(headings), n)
    _finite("headings", headings)
    for name, ids in (("missed", missed), ("saturated", saturated)):
        if any(k >= n for k in ids):
            raise WireError(f"field `{name}` names an agent out of range")
    return m


def decode_manifest(buf: bytes) -> Manifest:
    _frame(buf)
    r = _Reader(buf)
    h = r.header()
    swarm = r.string()
    n = r.varint(_U32)
    config = r.string()
    if len(buf) - r.i < 16:
        raise WireError("the message ends early")
    key = bytes(buf[r.i:r.i + 16])
    r.i += 16
    r.end()
    _from_world(h)
    return Manifest(h, swarm, n, config, key)


# --- Writing ----------------------------------------------------------------------------

def _varint(out: bytearray, value: int) -> None:
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)


def _header(out: bytearray, agent_id: int, tick: int, seq: int) -> None:
    for v in (SCHEMA_VERSION, AGENT, agent_id, tick, seq):
        _varint(out, v)


def encode_command(run_key: bytes, key_expr: str, agent_id: int, tick: int, seq: int, velocity,
                   report: Report | None = None) -> bytes:
    """A sealed command from agent `agent_id`, with its report (its fit and counters) for the
    monitor if any; refuses a non-finite velocity or estimate."""
    vx, vy = (float(v) for v in velocity)
    _finite("velocity", (vx, vy))
    out = bytearray()
    _header(out, agent_id, tick, seq)
    out += struct.pack("<dd", vx, vy)
    if report is None:
        out.append(0)
    else:
        _finite("report.alpha_o", [report.alpha_o])
        _finite("report.s_o", [report.s_o])
        out.append(1)
        out += struct.pack("<dd", report.alpha_o, report.s_o)
        _varint(out, report.rejected)
        _varint(out, report.degenerate)
        _varint(out, len(report.exclusions))
        for agent, tick in report.exclusions:
            _varint(out, agent)
            _varint(out, tick)
    return bytes(out) + tag(run_key, key_expr, bytes(out))
