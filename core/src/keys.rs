//! Every key expression of a run, under one prefix `enclose/<swarm>`. No other module
//! formats a key.
//!
//! | key | from | to | payload |
//! |---|---|---|---|
//! | `enclose/<swarm>/obs/<k>` | world | agent k | [`Observation`](crate::wire::Observation) |
//! | `enclose/<swarm>/cmd/<k>` | agent k | world | [`Command`](crate::wire::Command) |
//! | `enclose/<swarm>/state` | world | monitor | [`State`](crate::wire::State) |
//! | `enclose/<swarm>/manifest` | world (queryable) | anyone | [`Manifest`](crate::wire::Manifest) |
//! | `enclose/<swarm>/recent/state` | world (queryable) | a successor monitor | its last `[monitor] recovery_ticks` [`State`](crate::wire::State)s, one reply each, the bytes it published on `state` |
//! | `enclose/<swarm>/alive/<role>/<k>` | each process | liveliness | token, no payload |
//! | `enclose/<swarm>/monitor/status` | monitor | anyone | JSON |
//!
//! Agent k's telemetry travels in its command and the world relays it in the state (wire
//! schema 4); `telemetry/<k>` is only the name of its channel in `recording.mcap`, which
//! nobody publishes on.

use crate::config::valid_name;

/// Roles that hold a liveliness token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// The world (one per run, id 0).
    World,
    /// Agent k.
    Agent,
    /// A monitor.
    Monitor,
    /// The wire-level fault injector (`enclose inject`), for runs that declare `garbage`.
    Injector,
}

impl Role {
    fn segment(self) -> &'static str {
        match self {
            Role::World => "world",
            Role::Agent => "agent",
            Role::Monitor => "monitor",
            Role::Injector => "injector",
        }
    }
}

/// An invalid swarm name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("swarm name `{0}` must be 1-64 ASCII letters, digits, `-` or `_`")]
pub struct SwarmNameError(pub String);

/// The key expressions of one swarm.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    /// Keys for swarm `swarm`.
    pub fn new(swarm: &str) -> Result<Self, SwarmNameError> {
        if !valid_name(swarm) {
            return Err(SwarmNameError(swarm.to_string()));
        }
        Ok(Self {
            prefix: format!("enclose/{swarm}"),
        })
    }

    /// `enclose/<swarm>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Agent k's observations, world to agent.
    pub fn obs(&self, agent_id: usize) -> String {
        format!("{}/obs/{agent_id}", self.prefix)
    }

    /// All observation keys.
    pub fn obs_all(&self) -> String {
        format!("{}/obs/*", self.prefix)
    }

    /// Agent k's commands, agent to world.
    pub fn cmd(&self, agent_id: usize) -> String {
        format!("{}/cmd/{agent_id}", self.prefix)
    }

    /// All command keys.
    pub fn cmd_all(&self) -> String {
        format!("{}/cmd/*", self.prefix)
    }

    /// Agent k's telemetry (its own alpha_o and s_o, relayed by the world in the state):
    /// the name of its channel in `recording.mcap`, not a key anyone publishes on.
    pub fn telemetry(&self, agent_id: usize) -> String {
        format!("{}/telemetry/{agent_id}", self.prefix)
    }

    /// Ground truth, world to monitor, every tick.
    pub fn state(&self) -> String {
        format!("{}/state", self.prefix)
    }

    /// The world's recent states (a queryable served by the world): a monitor that takes
    /// over from one that died asks it for the ticks it missed. Each reply is a state exactly
    /// as published, sealed for [`Keys::state`], not for this key.
    pub fn recent_states(&self) -> String {
        format!("{}/recent/state", self.prefix)
    }

    /// The run's manifest (a queryable served by the world).
    pub fn manifest(&self) -> String {
        format!("{}/manifest", self.prefix)
    }

    /// The liveliness token of one process.
    pub fn alive(&self, role: Role, id: usize) -> String {
        format!("{}/alive/{}/{id}", self.prefix, role.segment())
    }

    /// Every liveliness token of one role.
    pub fn alive_role(&self, role: Role) -> String {
        format!("{}/alive/{}/*", self.prefix, role.segment())
    }

    /// Every liveliness token of the swarm, of any role.
    pub fn alive_all(&self) -> String {
        format!("{}/alive/*/*", self.prefix)
    }

    /// Every key of the swarm, `enclose/<swarm>/**` (for ACLs and recorders).
    pub fn all(&self) -> String {
        format!("{}/**", self.prefix)
    }

    /// Where an `external` target's position comes from (anyone may publish it).
    pub fn target(&self) -> String {
        format!("{}/target", self.prefix)
    }

    /// The monitor's JSON status stream.
    pub fn monitor_status(&self) -> String {
        format!("{}/monitor/status", self.prefix)
    }

    /// The numeric id at the end of a key of this swarm (`.../cmd/3` gives 3), if any.
    pub fn trailing_id(key: &str) -> Option<usize> {
        key.rsplit('/').next()?.parse().ok()
    }

    /// What a key of this swarm carries, or `None` for a key that is not one of ours (or
    /// names an id in a non-canonical way such as `cmd/01`).
    pub fn topic(&self, key: &str) -> Option<Topic> {
        let rest = key.strip_prefix(self.prefix.as_str())?.strip_prefix('/')?;
        let id = |s: &str| -> Option<usize> {
            let k: usize = s.parse().ok()?;
            (k.to_string() == s).then_some(k)
        };
        let parts: Vec<&str> = rest.split('/').collect();
        Some(match parts.as_slice() {
            ["obs", k] => Topic::Obs(id(k)?),
            ["cmd", k] => Topic::Cmd(id(k)?),
            ["telemetry", k] => Topic::Telemetry(id(k)?),
            ["state"] => Topic::State,
            ["manifest"] => Topic::Manifest,
            ["target"] => Topic::Target,
            ["monitor", "status"] => Topic::MonitorStatus,
            ["alive", role, k] => {
                let role = [Role::World, Role::Agent, Role::Monitor, Role::Injector]
                    .into_iter()
                    .find(|r| r.segment() == *role)?;
                Topic::Alive(role, id(k)?)
            }
            _ => return None,
        })
    }
}

/// What one key of a swarm carries (the table at the top of this module).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// `obs/<k>`: agent k's observations.
    Obs(usize),
    /// `cmd/<k>`: agent k's commands.
    Cmd(usize),
    /// `telemetry/<k>`: agent k's telemetry, as recorded (relayed in the state on the wire).
    Telemetry(usize),
    /// `state`: the truth.
    State,
    /// `manifest`: the run (queryable).
    Manifest,
    /// `target`: an external target's position.
    Target,
    /// `monitor/status`: the monitor's JSON status.
    MonitorStatus,
    /// `alive/<role>/<k>`: a liveliness token.
    Alive(Role, usize),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_under_the_prefix() {
        let k = Keys::new("run-1").unwrap();
        assert_eq!(k.obs(3), "enclose/run-1/obs/3");
        assert_eq!(k.cmd_all(), "enclose/run-1/cmd/*");
        assert_eq!(k.recent_states(), "enclose/run-1/recent/state");
        assert_eq!(k.topic(&k.recent_states()), None, "never heard as a topic");
        assert_eq!(k.alive(Role::Agent, 2), "enclose/run-1/alive/agent/2");
        assert_eq!(Keys::trailing_id(&k.cmd(17)), Some(17));
        assert_eq!(Keys::trailing_id(&k.state()), None);
        assert_eq!(k.topic(&k.obs(3)), Some(Topic::Obs(3)));
        assert_eq!(k.topic(&k.cmd(0)), Some(Topic::Cmd(0)));
        assert_eq!(k.topic(&k.telemetry(12)), Some(Topic::Telemetry(12)));
        assert_eq!(k.topic(&k.state()), Some(Topic::State));
        assert_eq!(k.topic(&k.monitor_status()), Some(Topic::MonitorStatus));
        assert_eq!(
            k.topic(&k.alive(Role::Monitor, 0)),
            Some(Topic::Alive(Role::Monitor, 0))
        );
        assert_eq!(k.topic("enclose/run-1/cmd/01"), None);
        assert_eq!(k.topic("enclose/run-2/cmd/1"), None);
        assert_eq!(k.topic("enclose/run-1/cmd/1/x"), None);
        assert!(Keys::new("bad/name").is_err());
        assert!(Keys::new("**").is_err());
    }

    #[test]
    fn every_liveliness_token_is_under_alive_all() {
        let k = Keys::new("run-1").unwrap();
        assert_eq!(k.alive_all(), "enclose/run-1/alive/*/*");
        for role in [Role::World, Role::Agent, Role::Monitor, Role::Injector] {
            assert_eq!(k.topic(&k.alive(role, 7)), Some(Topic::Alive(role, 7)));
        }
    }
}
