//! Zenoh session setup shared by every binary.
//!
//! Every process takes the same flags ([`ZenohArgs`], flattened into its clap parser). The
//! defaults suit one machine: the world is a peer that listens on loopback, agents and the
//! monitor are clients that connect to it; multicast and gossip scouting are off, so nothing
//! is found that was not named.

use std::path::PathBuf;
use std::time::Duration;

use zenoh::bytes::Encoding;
use zenoh::config::WhatAmI;
use zenoh::Config;

/// The default endpoint: the world listens here and everyone else connects here.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Zenoh's transmit queues, in batches per priority (`transport/link/tx/queue/size`; Zenoh
/// allows 1 to 16 and allocates them lazily, as they fill). Zenoh's default is 2, and an
/// express message takes a batch of its own: a router forwarding n agents' commands that
/// arrive at once (every tick) to the world's one link has 2 free batches, and a droppable
/// (realtime) command that waits more than `wait_before_drop` (1 ms) for a third is
/// dropped. A router descheduled for a millisecond under load then lost a tick-0 answer:
/// the world's priming waited its command timeout (2 s) and the agent missed the first
/// ticks. 16 batches hold 16 commands at once for `real_time` (realtime observations,
/// states and commands) and `data_high` (lockstep's, which block instead of dropping).
/// Routers only (`enclose router`, the bench's, `enclose secure-config`'s router.json5):
/// every other session keeps Zenoh's 2, because each link then cycles through 16 batches
/// of 64 KB, which slowed a large lockstep world (BENCHMARKS.md, "Transmit queue depth").
pub const TX_QUEUE_BATCHES: [(&str, u8); 2] = [("real_time", 16), ("data_high", 16)];

/// Zenoh flags common to every enclose binary.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ZenohArgs {
    /// Zenoh mode: `peer`, `client` or `router` [default: peer for the world, client otherwise].
    #[arg(long, value_parser = ["peer", "client", "router"])]
    pub mode: Option<String>,
    /// Endpoint to connect to, e.g. `tcp/192.168.1.10:7447` (repeatable).
    #[arg(
        long,
        value_name = "ENDPOINT",
        env = "ENCLOSE_CONNECT",
        value_delimiter = ','
    )]
    pub connect: Vec<String>,
    /// Endpoint to listen on, e.g. `tcp/0.0.0.0:7447` (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A stock Zenoh JSON5 configuration file; the flags above are applied on top of it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Turn multicast scouting on (off by default: endpoints are named, not discovered).
    #[arg(long)]
    pub multicast_scouting: bool,
    /// Zenoh's low-latency unicast transport (`transport/unicast/lowlatency` on,
    /// `transport/unicast/qos/enabled` off): about half the round trip, but one priority for
    /// everything and no fragmentation (a message over 64511 bytes, the wire's
    /// LOWLATENCY_MAX_MESSAGE_BYTES, is lost). Every process of a run must be given it, and
    /// the run's config must say `[transport] lowlatency = true`; a process that disagrees
    /// with the run refuses to join.
    #[arg(long, env = "ENCLOSE_LOWLATENCY")]
    pub lowlatency: bool,
}

pub use enclose_core::wire::LOWLATENCY_MAX_MESSAGE_BYTES;

/// Why a session could not be configured or opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The JSON5 file could not be read or parsed.
    #[error("cannot use Zenoh config {path}: {detail}")]
    ConfigFile {
        /// File.
        path: PathBuf,
        /// Zenoh's complaint.
        detail: String,
    },
    /// A flag value Zenoh does not accept (a malformed endpoint, say).
    #[error("bad Zenoh setting `{key}` = {value}: {detail}")]
    Setting {
        /// Zenoh config key.
        key: String,
        /// Value tried.
        value: String,
        /// Zenoh's complaint.
        detail: String,
    },
    /// Opening the session failed (nothing listening at the endpoint, port taken...).
    #[error("cannot open the Zenoh session: {0}")]
    Open(String),
}

/// Which side of the default topology a process is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefaultRole {
    /// The world: peer mode, listens on [`DEFAULT_ENDPOINT`] unless told otherwise.
    Listener,
    /// Agents and monitors: client mode, connect to [`DEFAULT_ENDPOINT`] unless told otherwise.
    Connector,
}

fn set(config: &mut Config, key: &str, value: String) -> Result<(), SessionError> {
    config
        .insert_json5(key, &value)
        .map_err(|e| SessionError::Setting {
            key: key.to_string(),
            value,
            detail: e.to_string(),
        })
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

impl ZenohArgs {
    /// Build the Zenoh configuration. `connect_wait` is how long a client keeps retrying to
    /// reach its endpoint at start (so agents may start before the world).
    pub fn to_config(
        &self,
        role: DefaultRole,
        connect_wait: Duration,
    ) -> Result<Config, SessionError> {
        let mut config = match &self.zenoh_config {
            Some(path) => Config::from_file(path).map_err(|e| SessionError::ConfigFile {
                path: path.clone(),
                detail: e.to_string(),
            })?,
            None => Config::default(),
        };
        let from_file = self.zenoh_config.is_some();
        let mode = match (&self.mode, role) {
            (Some(m), _) => Some(m.clone()),
            (None, _) if from_file => None,
            (None, DefaultRole::Listener) => Some("peer".to_string()),
            (None, DefaultRole::Connector) => Some("client".to_string()),
        };
        if let Some(mode) = &mode {
            set(&mut config, "mode", format!("{mode:?}"))?;
        }
        let mut connect = self.connect.clone();
        let mut listen = self.listen.clone();
        if !from_file && connect.is_empty() && listen.is_empty() {
            match role {
                DefaultRole::Listener => listen.push(DEFAULT_ENDPOINT.to_string()),
                DefaultRole::Connector => connect.push(DEFAULT_ENDPOINT.to_string()),
            }
        }
        if !connect.is_empty() {
            set(&mut config, "connect/endpoints", json_list(&connect))?;
        }
        if !listen.is_empty() {
            set(&mut config, "listen/endpoints", json_list(&listen))?;
        }
        if !from_file || self.multicast_scouting {
            set(
                &mut config,
                "scouting/multicast/enabled",
                self.multicast_scouting.to_string(),
            )?;
        }
        if self.lowlatency {
            // Zenoh refuses `lowlatency` with `qos` on ("'qos' and 'lowlatency' options are
            // incompatible"): the low-latency transport has one priority.
            set(&mut config, "transport/unicast/lowlatency", "true".into())?;
            set(&mut config, "transport/unicast/qos/enabled", "false".into())?;
        }
        if !from_file {
            set(&mut config, "scouting/gossip/enabled", "false".into())?;
            if mode.as_deref() == Some("router") {
                for (priority, batches) in TX_QUEUE_BATCHES {
                    set(
                        &mut config,
                        &format!("transport/link/tx/queue/size/{priority}"),
                        batches.to_string(),
                    )?;
                }
            }
            // Keep retrying to reach the endpoint for `connect_wait`, quickly at first and at
            // least 4 times a second (a restarted router is found again within 250 ms).
            let is_client = mode.as_deref() == Some("client");
            if is_client {
                set(
                    &mut config,
                    "connect/timeout_ms",
                    connect_wait.as_millis().to_string(),
                )?;
                set(
                    &mut config,
                    "connect/retry",
                    r#"{"period_init_ms": 50, "period_max_ms": 250, "period_increase_factor": 2}"#
                        .into(),
                )?;
            }
        }
        Ok(config)
    }

    /// Build the configuration and open the session.
    pub fn open(
        &self,
        role: DefaultRole,
        connect_wait: Duration,
    ) -> Result<zenoh::Session, SessionError> {
        use zenoh::Wait;
        let config = self.to_config(role, connect_wait)?;
        let hint = open_hint(&config);
        zenoh::open(config)
            .wait()
            .map_err(|e| SessionError::Open(format!("{e}{hint}")))
    }
}

/// What to check when a session cannot be opened: a secure router closes every attempt of
/// a client whose user/password or certificate it does not accept, which looks like a
/// timeout from here.
fn open_hint(config: &Config) -> String {
    let set = |key: &str| {
        config
            .get_json(key)
            .is_ok_and(|v| v != "null" && !v.is_empty())
    };
    let mut what = Vec::new();
    if set("transport/auth/usrpwd/user") {
        what.push("its user/password (transport.auth.usrpwd)");
    }
    if set("transport/link/tls/connect_certificate_base64")
        || set("transport/link/tls/connect_certificate")
    {
        what.push("its TLS certificate (signed by the router's CA?)");
    }
    let endpoints = config.get_json("connect/endpoints").unwrap_or_default();
    if what.is_empty() {
        format!(
            " (nothing accepted a session at {endpoints}: is the world or the router up there?)"
        )
    } else {
        format!(
            " (nothing accepted a session at {endpoints}: is the router up? A secure router refuses a client, attempt after attempt, when it does not accept {}; RUST_LOG=zenoh_transport=debug shows each attempt)",
            what.join(" or ")
        )
    }
}

/// The Zenoh encoding of every postcard message of ours.
pub fn wire_encoding() -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(enclose_core::wire::SCHEMA_NAME)
}

/// The mode name Zenoh reports for a `WhatAmI`, for logs.
pub fn mode_name(w: WhatAmI) -> &'static str {
    match w {
        WhatAmI::Router => "router",
        WhatAmI::Peer => "peer",
        WhatAmI::Client => "client",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--help` is read by people: no rustdoc link markup, and the size limit it names is the
    /// wire's.
    #[test]
    fn the_lowlatency_help_is_plain_text_with_the_wires_limit() {
        use clap::Args as _;
        let mut cmd = ZenohArgs::augment_args(clap::Command::new("t"));
        let help = cmd.render_long_help().to_string();
        assert!(!help.contains("[`"), "{help}");
        assert!(
            help.contains(&format!("over {LOWLATENCY_MAX_MESSAGE_BYTES} bytes")),
            "{help}"
        );
    }

    #[test]
    fn defaults_give_a_listening_peer_and_a_connecting_client() {
        let args = ZenohArgs::default();
        let world = args
            .to_config(DefaultRole::Listener, Duration::from_secs(1))
            .unwrap();
        assert_eq!(world.get_json("mode").unwrap(), "\"peer\"");
        assert!(world
            .get_json("listen/endpoints")
            .unwrap()
            .contains("127.0.0.1:7447"));
        assert_eq!(
            world.get_json("scouting/multicast/enabled").unwrap(),
            "false"
        );
        let agent = args
            .to_config(DefaultRole::Connector, Duration::from_secs(3))
            .unwrap();
        assert_eq!(agent.get_json("mode").unwrap(), "\"client\"");
        assert!(agent
            .get_json("connect/endpoints")
            .unwrap()
            .contains("127.0.0.1:7447"));
    }

    #[test]
    fn a_stock_zenoh_config_file_is_read_and_flags_apply_on_top() {
        let dir = std::env::temp_dir().join(format!("enclose-zcfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("zenoh.json5");
        std::fs::write(
            &file,
            r#"{ mode: "client", connect: { endpoints: ["tcp/10.0.0.1:7447"] } }"#,
        )
        .unwrap();
        let args = ZenohArgs {
            zenoh_config: Some(file.clone()),
            ..Default::default()
        };
        let c = args
            .to_config(DefaultRole::Listener, Duration::from_secs(1))
            .unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"client\"");
        assert!(c
            .get_json("connect/endpoints")
            .unwrap()
            .contains("10.0.0.1:7447"));
        let args = ZenohArgs {
            zenoh_config: Some(file),
            connect: vec!["tcp/127.0.0.1:9000".into()],
            ..Default::default()
        };
        let c = args
            .to_config(DefaultRole::Listener, Duration::from_secs(1))
            .unwrap();
        assert!(c
            .get_json("connect/endpoints")
            .unwrap()
            .contains("127.0.0.1:9000"));
        let missing = ZenohArgs {
            zenoh_config: Some(dir.join("nope.json5")),
            ..Default::default()
        };
        assert!(matches!(
            missing.to_config(DefaultRole::Listener, Duration::from_secs(1)),
            Err(SessionError::ConfigFile { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_router_gets_deep_transmit_queues_and_nobody_else() {
        let router = ZenohArgs {
            mode: Some("router".into()),
            ..Default::default()
        }
        .to_config(DefaultRole::Listener, Duration::from_secs(1))
        .unwrap();
        let client = ZenohArgs::default()
            .to_config(DefaultRole::Connector, Duration::from_secs(1))
            .unwrap();
        for (priority, batches) in TX_QUEUE_BATCHES {
            let key = format!("transport/link/tx/queue/size/{priority}");
            assert_eq!(router.get_json(&key).unwrap(), batches.to_string(), "{key}");
            assert_eq!(client.get_json(&key).unwrap(), "2", "{key}");
        }
    }

    #[test]
    fn lowlatency_turns_the_low_latency_transport_on_and_qos_off() {
        let key = |c: &Config, k: &str| c.get_json(k).unwrap();
        let default = ZenohArgs::default()
            .to_config(DefaultRole::Connector, Duration::from_secs(1))
            .unwrap();
        assert_eq!(key(&default, "transport/unicast/lowlatency"), "false");
        assert_eq!(key(&default, "transport/unicast/qos/enabled"), "true");
        let args = ZenohArgs {
            lowlatency: true,
            ..Default::default()
        };
        for role in [DefaultRole::Listener, DefaultRole::Connector] {
            let c = args.to_config(role, Duration::from_secs(1)).unwrap();
            assert_eq!(key(&c, "transport/unicast/lowlatency"), "true");
            assert_eq!(key(&c, "transport/unicast/qos/enabled"), "false");
        }
    }

    #[test]
    fn a_bad_endpoint_names_the_setting() {
        let args = ZenohArgs {
            connect: vec!["not an endpoint".into()],
            ..Default::default()
        };
        let err = args
            .to_config(DefaultRole::Connector, Duration::from_secs(1))
            .unwrap_err();
        assert!(err.to_string().contains("connect/endpoints"), "{err}");
    }
}
