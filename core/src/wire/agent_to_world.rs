//! Agent k to the world: its command, which carries its report for the monitor; the world
//! relays each admitted command's report, with the command's header, as a [`Telemetry`]
//! entry of its next state.

use serde::{Deserialize, Serialize};

use super::{check_agent_sender, check_finite, grown, Header, Limits, Message, Point, WireError};

/// Agent k's command for tick `header.tick`, in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Command {
    /// Sender is the agent; `tick` is the tick of the observation it answers.
    pub header: Header,
    /// The agent's input for the tick, two floats whose meaning is the run's model's
    /// ([`crate::input::Input`]): for single integrators `u_k` in agent k's frame (eq. 17),
    /// for unicycles the robot's inputs `[v, omega]` (m/s, rad/s).
    pub velocity: Point,
    /// What the agent made of the observation, for the monitor (relayed by the world in
    /// its state); none when its law commanded without a fit.
    pub report: Option<Report>,
}

/// What agent k computed at tick `header.tick`, for the monitor: its own estimate of the
/// optimal similarity (in its own frame and scale), its health counters, and the agents it
/// excluded (failover).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Report {
    /// `alpha_o` in the agent's frame, rad: the world's plus the agent's frame rotation (with
    /// failover, of the team it still counts on, with the team's pattern).
    pub alpha_o: f64,
    /// `s_o` as the agent sees it: the world's times the agent's (effective) scale.
    pub s_o: f64,
    /// Observations this agent rejected so far (undecodable or invalid).
    pub rejected: u64,
    /// Observations it could not compute a command from (degenerate fit).
    pub degenerate: u64,
    /// Every agent it excluded so far (itself included) and on which tick, sorted by agent,
    /// each once; empty without failover.
    #[serde(deserialize_with = "grown")]
    #[cfg_attr(feature = "schema", schemars(with = "Vec<Exclusion>"))]
    pub exclusions: Vec<Exclusion>,
}

/// One exclusion an agent made (failover): which agent, itself included, and on which tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Exclusion {
    /// The agent excluded.
    pub agent: u32,
    /// The tick of the observation it was excluded at.
    pub tick: u64,
}

/// An agent's exclusions at `header.tick`: at most one per agent of the run, sorted by agent
/// (so each once), none from a later tick than the report's.
fn check_exclusions(
    exclusions: &[Exclusion],
    header: &Header,
    limits: &Limits,
) -> Result<(), WireError> {
    let n = limits.n_agents;
    if exclusions.len() > n {
        return Err(WireError::TooMany {
            field: "exclusions",
            max: n,
            got: exclusions.len(),
        });
    }
    for (i, e) in exclusions.iter().enumerate() {
        if e.agent as usize >= n {
            return Err(WireError::Exclusions(format!(
                "agent {} is not in the run (ids 0..{n})",
                e.agent
            )));
        }
        if e.tick > header.tick {
            return Err(WireError::Exclusions(format!(
                "agent {} excluded at tick {}, after the report's tick {}",
                e.agent, e.tick, header.tick
            )));
        }
        if i > 0 && exclusions[i - 1].agent >= e.agent {
            return Err(WireError::Exclusions(format!(
                "agent {} after agent {}: not sorted by agent, each once",
                e.agent,
                exclusions[i - 1].agent
            )));
        }
    }
    Ok(())
}

impl Report {
    fn within_limits(&self, header: &Header, limits: &Limits) -> Result<(), WireError> {
        check_finite("alpha_o", [self.alpha_o])?;
        check_finite("s_o", [self.s_o])?;
        check_exclusions(&self.exclusions, header, limits)
    }
}

impl Message for Command {
    const KIND: &'static str = "command";
    fn header(&self) -> &Header {
        &self.header
    }
    fn within_limits(&self, limits: &Limits) -> Result<(), WireError> {
        check_agent_sender(&self.header, limits)?;
        check_finite("velocity", self.velocity)?;
        self.report
            .as_ref()
            .map_or(Ok(()), |r| r.within_limits(&self.header, limits))
    }
}

/// One command's [`Report`] with the command's header, as the world relays it in its
/// state ([`State::telemetry`](super::State::telemetry)) and the monitor takes it: what
/// agent k computed at tick `header.tick`. Not published on a key of its own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Telemetry {
    /// The command's: sender the agent, the tick it answered, its sequence number.
    pub header: Header,
    /// `alpha_o` in the agent's frame, rad: the world's plus the agent's frame rotation.
    pub alpha_o: f64,
    /// `s_o` as the agent sees it: the world's times the agent's (effective) scale.
    pub s_o: f64,
    /// Observations this agent rejected so far (undecodable or invalid).
    pub rejected: u64,
    /// Observations it could not compute a command from (degenerate fit).
    pub degenerate: u64,
    /// The agents it excluded so far and on which tick, sorted by agent (schema 5; absent,
    /// so empty, in a recording of schema 4).
    #[serde(default, deserialize_with = "grown")]
    #[cfg_attr(feature = "schema", schemars(with = "Vec<Exclusion>"))]
    pub exclusions: Vec<Exclusion>,
}

impl Telemetry {
    /// What the world relays of `command`: its report with its header (none without one).
    pub fn relayed(command: &Command) -> Option<Self> {
        command.report.as_ref().map(|r| Self {
            header: command.header,
            alpha_o: r.alpha_o,
            s_o: r.s_o,
            rejected: r.rejected,
            degenerate: r.degenerate,
            exclusions: r.exclusions.clone(),
        })
    }
}

impl Message for Telemetry {
    const KIND: &'static str = "telemetry";
    fn header(&self) -> &Header {
        &self.header
    }
    fn within_limits(&self, limits: &Limits) -> Result<(), WireError> {
        check_agent_sender(&self.header, limits)?;
        check_finite("alpha_o", [self.alpha_o])?;
        check_finite("s_o", [self.s_o])?;
        check_exclusions(&self.exclusions, &self.header, limits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{decode, encode, NodeId, RunKey, SCHEMA_VERSION, TAG_BYTES};

    const LIMITS: Limits = Limits {
        n_agents: 2,
        steps: 10,
    };

    #[test]
    fn golden_bytes_of_a_command() {
        // Pins the layout: any change here is a wire change and needs a SCHEMA_VERSION bump.
        const KEY: RunKey = RunKey([0x5a; 16]);
        const CMD_2: &str = "enclose/t/cmd/2";
        let c = Command {
            header: Header::new(NodeId::Agent(2), 5, 7),
            velocity: [1.0, -0.5],
            report: Some(Report {
                alpha_o: 0.25,
                s_o: 2.0,
                rejected: 3,
                degenerate: 300,
                exclusions: vec![
                    Exclusion { agent: 0, tick: 3 },
                    Exclusion {
                        agent: 2,
                        tick: 200,
                    },
                ],
            }),
        };
        let bytes = encode(&c, &KEY, CMD_2).unwrap();
        let mut body = vec![SCHEMA_VERSION as u8, 1, 2, 5, 7];
        body.extend_from_slice(&1.0f64.to_le_bytes());
        body.extend_from_slice(&(-0.5f64).to_le_bytes());
        body.push(1); // Some
        body.extend_from_slice(&0.25f64.to_le_bytes());
        body.extend_from_slice(&2.0f64.to_le_bytes());
        body.extend_from_slice(&[3, 0xac, 0x02]); // 3, then 300 as a two-byte varint
        body.extend_from_slice(&[2, 0, 3, 2, 0xc8, 0x01]); // two (agent, tick), 200 in two bytes
        assert_eq!(&bytes[..body.len()], &body[..]);
        assert_eq!(&bytes[body.len()..], &KEY.tag(CMD_2, &body)[..]);
        assert_eq!(bytes.len(), body.len() + TAG_BYTES);
        // No report: one zero byte after the velocity.
        let bare = encode(&Command { report: None, ..c }, &KEY, CMD_2).unwrap();
        assert_eq!(bare[5 + 16], 0);
        assert_eq!(bare.len(), 5 + 16 + 1 + TAG_BYTES);
    }

    fn report() -> Report {
        Report {
            alpha_o: 0.1,
            s_o: 0.9,
            rejected: 2,
            degenerate: 1,
            exclusions: vec![Exclusion { agent: 0, tick: 2 }],
        }
    }

    #[test]
    fn a_command_carries_its_report_and_a_bad_one_is_rejected() {
        let (key, on) = (RunKey([3; 16]), "enclose/t/cmd/1");
        let c = Command {
            header: Header::new(NodeId::Agent(1), 3, 2),
            velocity: [0.5, -0.5],
            report: Some(report()),
        };
        let open =
            |c: &Command| decode::<Command>(&encode(c, &key, on).unwrap(), &key, on, &LIMITS);
        assert_eq!(open(&c).unwrap(), c);
        let t = Telemetry::relayed(&c).unwrap();
        assert_eq!(
            (t.header, t.alpha_o, t.s_o, t.rejected, t.degenerate),
            (c.header, 0.1, 0.9, 2, 1)
        );
        assert_eq!(t.exclusions, report().exclusions);
        let bare = Command {
            report: None,
            ..c.clone()
        };
        assert_eq!(open(&bare).unwrap(), bare);
        assert_eq!(Telemetry::relayed(&bare), None);
        let nan = Command {
            report: Some(Report {
                s_o: f64::NAN,
                ..report()
            }),
            ..c
        };
        assert_eq!(open(&nan), Err(WireError::NotFinite("s_o")));
    }

    /// Exclusions: ids in range, sorted by agent and each once, none from a later tick than
    /// the report's, at most one per agent; in a command and in relayed telemetry alike.
    #[test]
    fn bad_exclusions_are_rejected_naming_what_is_wrong() {
        let (key, on) = (RunKey([3; 16]), "enclose/t/cmd/1");
        let with = |exclusions: Vec<(u32, u64)>| Command {
            header: Header::new(NodeId::Agent(1), 3, 2),
            velocity: [0.5, -0.5],
            report: Some(Report {
                exclusions: exclusions
                    .into_iter()
                    .map(|(agent, tick)| Exclusion { agent, tick })
                    .collect(),
                ..report()
            }),
        };
        let open = |c: &Command| {
            let opened = decode::<Command>(&encode(c, &key, on).unwrap(), &key, on, &LIMITS);
            let relayed = Telemetry::relayed(c).unwrap().within_limits(&LIMITS);
            assert_eq!(opened.as_ref().err(), relayed.as_ref().err());
            opened
        };
        assert!(open(&with(vec![(0, 3), (1, 1)])).is_ok());
        for (bad, says) in [
            (vec![(2, 1)], "not in the run"),
            (vec![(0, 4)], "after the report's tick"),
            (vec![(1, 1), (0, 1)], "not sorted"),
            (vec![(1, 1), (1, 2)], "not sorted"),
        ] {
            match open(&with(bad.clone())) {
                Err(WireError::Exclusions(why)) => assert!(why.contains(says), "{bad:?}: {why}"),
                other => panic!("{bad:?}: {other:?}"),
            }
        }
        assert!(matches!(
            open(&with(vec![(0, 1), (1, 1), (1, 2)])),
            Err(WireError::TooMany {
                field: "exclusions",
                max: 2,
                got: 3
            })
        ));
    }

    /// A relayed telemetry entry recorded (as JSON) by a schema-4 monitor has no exclusions:
    /// it still reads, with none.
    #[test]
    fn schema_4_telemetry_reads_with_no_exclusions() {
        let json = r#"{"header":{"schema":4,"sender":{"Agent":1},"tick":3,"seq":3},"alpha_o":0.1,"s_o":0.9,"rejected":0,"degenerate":0}"#;
        let t: Telemetry = serde_json::from_str(json).unwrap();
        assert!(t.exclusions.is_empty());
        assert!(t.within_limits(&LIMITS).is_ok());
    }
}
