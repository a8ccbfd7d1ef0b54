"""An enclose agent in Python: subclass `Agent`, override `command`, call `main`.

The kit joins the run (docs/wire.md, "Joining a run"), admits only sealed, valid, fresh
observations, normalises them when the run says so (`swarm.normalise`, paper section 6.1),
calls your `command` once per observation it answers (the newest waiting), and publishes the
command with its report (alpha_o, s_o and the counters), which the world relays to the
monitor in its state. A `command` that raises or returns something that is not a pair of
finite numbers sends nothing for that tick (the world counts it as missed, the monitor
reports it) and is counted as degenerate: the kit never publishes a NaN.
"""

from __future__ import annotations

import argparse
import math
import queue
import sys
import time
import traceback

import zenoh

from .run import Run, fit, join, session
from .wire import (
    ENCODING,
    Observation,
    Report,
    WireError,
    decode_observation,
    encode_command,
)

# The shortest wait for a vanished world token before leaving without the last tick: a
# genuine observation in the meantime means the world is still there.
MIN_WORLD_GRACE_S = 1.0


class Agent:
    """One agent. Override `command(obs) -> (vx, vy)`; `self.fit(obs)` gives alpha_o, s_o."""

    def __init__(self, run: Run, agent_id: int):
        if not 0 <= agent_id < run.n_agents:
            raise SystemExit(f"--id {agent_id} is out of range: this run has {run.n_agents} agents")
        model = run.config["swarm"].get("model", "single-integrator")
        if model != "single-integrator":
            # A unicycle's command is its inputs [v, omega], not a velocity (docs/wire.md,
            # "Command"): a velocity sent as one would drive the robot with garbage.
            raise SystemExit(
                f"this run's swarm.model is {model!r}, and enclose_kit's Agent commands single "
                "integrators (a velocity per agent): run enclose-agent for this agent"
            )
        if "failover" in run.config["swarm"]:
            # Failover predicts every teammate by the run's law and excludes the failed ones;
            # the kit's agents do not, and would go on counting on robots that stopped.
            raise SystemExit(
                "this run has [swarm.failover], which enclose_kit's Agent does not implement: "
                "run enclose-agent for this agent"
            )
        partial = [k for k in ("range", "k_nearest", "fov_deg") if k in run.config.get("sensing", {})]
        if partial:
            # A partial view fits the pattern over the agents in sight (core::view_fit); the
            # kit's agents fit over every agent and would read a partial view wrongly.
            raise SystemExit(
                f"this run has sensing.{partial[0]} (a partial view), which enclose_kit's Agent "
                "does not implement: run enclose-agent for this agent"
            )
        self.run = run
        self.id = agent_id
        self.gain = run.gain
        self.offsets = run.pattern_offsets()
        # c_k: this agent's place in the pattern centred on the target.
        self.offset = self.offsets[agent_id]
        self.rejected = 0
        self.degenerate = 0
        self._estimate: tuple[float, float] | None = None

    def command(self, obs: Observation) -> tuple[float, float]:
        """The velocity for this observation, in the agent's own frame."""
        raise NotImplementedError("override Agent.command")

    def fit(self, obs: Observation) -> tuple[float, float]:
        """alpha_o (eq. 9) and s_o (eq. 11) of the team as this agent senses it."""
        self._estimate = fit(self.offsets, obs.agents)
        return self._estimate

    # --- the loop ---------------------------------------------------------------------

    def _normalised(self, obs: Observation) -> Observation:
        pair = self.run.normalise
        if pair is None:
            return obs
        (ax, ay), (bx, by) = obs.agents[pair[0]], obs.agents[pair[1]]
        length = math.hypot(ax - bx, ay - by)
        if not (math.isfinite(length) and length > 1e-12):
            raise ValueError(f"the agreed pair {pair} is degenerate")
        f = 1.0 / length
        return Observation(obs.header, [(x * f, y * f) for x, y in obs.agents],
                           (obs.target[0] * f, obs.target[1] * f), obs.last)

    def _answer(self, obs: Observation, pubs, seq: int):
        """Compute and publish; the command's bytes, or None if nothing was sent (counted as
        degenerate)."""
        self._estimate = None
        try:
            o = self._normalised(obs)
            vx, vy = (float(v) for v in self.command(o))
            if not (math.isfinite(vx) and math.isfinite(vy)):
                raise ValueError(f"command ({vx}, {vy}) is not finite")
            alpha_o, s_o = self._estimate or fit(self.offsets, o.agents)
        except Exception:  # the user's law: anything it raises is a tick with no command
            self.degenerate += 1
            print(f"agent {self.id}: no command at tick {obs.header.tick}:\n{traceback.format_exc()}",
                  file=sys.stderr)
            return None
        run, tick = self.run, obs.header.tick
        report = Report(alpha_o, s_o, self.rejected, self.degenerate)
        command = encode_command(run.run_key, run.key("cmd", self.id), self.id, tick, seq, (vx, vy),
                                 report)
        pubs[0].put(command)
        return command

    def serve(self, s: zenoh.Session) -> None:
        """Answer the run's observations until it ends."""
        run, k = self.run, self.id
        events: queue.Queue = queue.Queue()
        # The last tick answered and the highest seq heard for it (read by the callback). A
        # lockstep world that waits for a command asks again: that tick, a higher seq. The
        # answer is then the same command once more (the first may have been lost on the
        # way); a copy of a message already heard (the same seq) is rejected.
        answered = [-1, -1]
        obs_key = run.key("obs", k)

        def on_obs(sample):
            try:
                obs = decode_observation(sample.payload.to_bytes(), run.run_key, obs_key, run.limits)
            except WireError:
                self.rejected += 1
                return
            tick, seq = obs.header.tick, obs.header.seq
            if tick < answered[0] or (tick == answered[0] and seq <= answered[1]):
                self.rejected += 1
                return
            if tick == answered[0]:
                answered[1] = seq
            events.put(("obs", obs))

        def on_world(sample):
            events.put(("world", sample.kind == zenoh.SampleKind.PUT))

        block = zenoh.CongestionControl.DROP if run.realtime else zenoh.CongestionControl.BLOCK
        fast = zenoh.Priority.REAL_TIME if run.realtime else zenoh.Priority.DATA_HIGH
        # Lockstep commands are batched, as enclose-agent's are (docs/wire.md, QoS): through
        # a router every agent's command shares one queue to the world, and an express
        # message takes a batch of it to itself.
        pubs = (
            s.declare_publisher(run.key("cmd", k), encoding=ENCODING, congestion_control=block,
                                priority=fast, express=run.realtime),
        )
        world = s.liveliness().declare_subscriber(run.key("alive/world", 0), on_world, history=True)
        sub = s.declare_subscriber(obs_key, on_obs)
        token = s.liveliness().declare_token(run.key("alive/agent", k))
        seq, answered_last, gone_since, sent = 0, False, None, None  # sent: (tick, bytes)
        try:
            while True:
                timeout = None if gone_since is None else max(0.0, gone_since + MIN_WORLD_GRACE_S - time.monotonic())
                try:
                    kind, value = events.get(timeout=timeout)
                except queue.Empty:
                    return  # the world's token is gone and nothing came from it
                batch = [(kind, value)]
                while True:  # take everything waiting; answer only the newest observation
                    try:
                        batch.append(events.get_nowait())
                    except queue.Empty:
                        break
                newest = None
                for kind, value in batch:
                    if kind == "world":
                        if not value and answered_last:
                            return
                        gone_since = None if value else time.monotonic()
                    else:
                        if gone_since is not None:
                            gone_since = time.monotonic()
                        if newest is None or value.header.tick > newest.header.tick:
                            newest = value
                if newest is not None and newest.header.tick > answered[0]:
                    answered[0], answered[1] = newest.header.tick, newest.header.seq
                    answered_last |= newest.last
                    command = self._answer(newest, pubs, seq)
                    if command is not None:
                        sent = (newest.header.tick, command)
                        seq += 1
                    if answered_last and gone_since is not None:
                        return
                elif newest is not None and sent is not None and sent[0] == newest.header.tick:
                    pubs[0].put(sent[1])  # the world asks again
        finally:
            token.undeclare()
            sub.undeclare()
            world.undeclare()


def main(agent_class=Agent, argv=None) -> int:
    """`python your_agent.py --id K --swarm NAME [--connect ENDPOINT]`: join and serve."""
    ap = argparse.ArgumentParser(description=(agent_class.__doc__ or "An enclose agent.").splitlines()[0])
    ap.add_argument("--id", type=int, required=True, help="this agent's id, 0-based")
    ap.add_argument("--swarm", default="default", help="the run's swarm name")
    ap.add_argument("--connect", action="append", default=[], help="endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--wait-world", type=float, default=60.0, help="how long to wait for the world, s")
    args = ap.parse_args(argv)
    with session(args.connect, args.wait_world) as s:
        run = join(s, args.swarm, args.wait_world)
        agent = agent_class(run, args.id)
        print(f"agent {args.id} joined {args.swarm} ({run.n_agents} agents, law {run.law})", file=sys.stderr)
        agent.serve(s)
    return 0
