//! How a run's processes reach each other: the topology, each side's Zenoh flags, and those
//! flags on a child's command line.

use std::path::Path;

use anyhow::{Context, Result};
use enclose_node::session::ZenohArgs;

use crate::procs::free_port;

/// How the processes reach each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    /// The default: the world is a peer listening on TCP loopback, the rest are its clients.
    PeerToPeer,
    /// The same over a unix socket.
    UnixSocket,
    /// Every process a client of a Zenoh router (opened in the bench process).
    Router,
    /// Peer-to-peer TCP on Zenoh's low-latency transport (`[transport] lowlatency`,
    /// `--lowlatency` on every process).
    LowLatency,
}

impl Topology {
    /// Name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Topology::PeerToPeer => "peer-to-peer tcp",
            Topology::UnixSocket => "unix socket",
            Topology::Router => "router tcp",
            Topology::LowLatency => "peer-to-peer tcp (lowlatency)",
        }
    }

    /// Whether every process runs Zenoh's low-latency transport.
    pub fn lowlatency(self) -> bool {
        self == Topology::LowLatency
    }
}

/// Where a run listens and connects: the world's flags, everyone else's flags.
#[derive(Debug, Clone)]
pub struct Endpoints {
    /// The world's (or the ping side's) Zenoh flags.
    pub world: ZenohArgs,
    /// Agents', the monitor's, the probe's (and the pong side's) flags.
    pub client: ZenohArgs,
}

impl Endpoints {
    /// Fresh endpoints for `topology`. `router`: the endpoint a router already listens on.
    pub fn new(topology: Topology, dir: &Path, router: Option<&str>) -> Result<Self> {
        let listen = |ep: String| ZenohArgs {
            listen: vec![ep],
            ..ZenohArgs::default()
        };
        let connect = |ep: String| ZenohArgs {
            connect: vec![ep],
            ..ZenohArgs::default()
        };
        Ok(match topology {
            Topology::PeerToPeer | Topology::LowLatency => {
                let ep = format!("tcp/127.0.0.1:{}", free_port()?);
                let lowlatency = topology.lowlatency();
                Self {
                    world: ZenohArgs {
                        lowlatency,
                        ..listen(ep.clone())
                    },
                    client: ZenohArgs {
                        lowlatency,
                        ..connect(ep)
                    },
                }
            }
            Topology::UnixSocket => {
                let ep = format!("unixsock-stream/{}", dir.join("zenoh.sock").display());
                Self {
                    world: listen(ep.clone()),
                    client: connect(ep),
                }
            }
            Topology::Router => {
                let ep = router
                    .context("the router topology needs a router")?
                    .to_string();
                Self {
                    world: ZenohArgs {
                        mode: Some("client".into()),
                        ..connect(ep.clone())
                    },
                    client: connect(ep),
                }
            }
        })
    }
}

/// The flags of `ZenohArgs`, for a child's command line.
pub fn zenoh_flags(args: &ZenohArgs) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(m) = &args.mode {
        v.extend(["--mode".to_string(), m.clone()]);
    }
    for c in &args.connect {
        v.extend(["--connect".to_string(), c.clone()]);
    }
    for l in &args.listen {
        v.extend(["--listen".to_string(), l.clone()]);
    }
    if args.lowlatency {
        v.push("--lowlatency".to_string());
    }
    v
}
